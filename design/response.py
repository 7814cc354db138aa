"""Predicted response of gain-table entries in the linear loop with the servo lag (issue #13).

Owns the design-side prediction of how each entry of a gain table behaves on a straight path,
in the loop ``tricycle check`` evaluates (:class:`~tricycle_workbench.design.robustness.LoopModel`:
the integrator chain ε_O′ = v ξ, ξ′ = (v/L′) γ, the law's row K of
:func:`~tricycle_workbench.design.derivation.feedback_row` at the controller's L, and the
first-order steering servo γ̈ = (u − γ̇)/τ, so that the wheel's rate γ̇ follows the law's commanded
rate u):

- the deterministic response from the design initial condition (ε_G, ξ, γ) = (e0, ξ0, 0)
  (:func:`predict`): peak commanded rate max|u|, peak wheel rate max|γ̇| (= max|u| without lag),
  peak |γ|, overshoot of ε_G = max(0, −min ε_G·sign e0)/|e0|, error distance
  J = (1/|e0|) ∫|ε_G||v| dt [m] and settling distance |v|·(last time |ε_G| > 2 % |e0|) [m];
  the response is propagated exactly (matrix exponential of the sampled step, vectorised over
  the entries), on a horizon set by the slowest closed-loop pole;
- the steady-state standard deviation of ε_G and ξ_r = ξ + γ caused by localizer pose noise on
  the measured ε_G and ξ (:class:`PoseNoise`): white, sampled at the control period T and held,
  or first-order Gauss–Markov with a correlation time; the loop is the ZOH-sampled one of
  ``check`` and the covariance solves a discrete Lyapunov equation
  (``scipy.linalg.solve_discrete_lyapunov``).

Units: metres, radians, seconds; J and the settling distance in metres travelled.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_discrete_lyapunov

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import check_fields, require_number
from tricycle_workbench.design.derivation import feedback_row, guide_point_of

__all__ = [
    "METRICS",
    "OPTIMIZE_RECORD_NULLABLE",
    "OPTIMIZE_RECORD_NUMBERS",
    "PREDICTED_FIELDS",
    "SETTLING_BAND",
    "PoseNoise",
    "ResponseThresholds",
    "check_optimize_record",
    "check_predicted",
    "closed_loop_matrices",
    "noise_std",
    "predict",
    "predict_table",
    "predicted_record",
]

#: Fraction of |e0| that defines the settling distance.
SETTLING_BAND = 0.02
#: The predicted metrics, in report order: name → unit.
METRICS = {
    "peak_rate_cmd": "rad/s",
    "peak_rate_wheel": "rad/s",
    "peak_steer": "rad",
    "overshoot": "-",
    "error_distance": "m",
    "settling_distance": "m",
    "std_eps": "m",
    "std_xi_r": "rad",
}

#: JSON key of each metric in a table's ``predicted.entries[i]``.
PREDICTED_FIELDS = {
    "peak_rate_cmd": "peak_rate_cmd_rad_s",
    "peak_rate_wheel": "peak_rate_wheel_rad_s",
    "peak_steer": "peak_steer_rad",
    "overshoot": "overshoot",
    "error_distance": "error_distance_m",
    "settling_distance": "settling_distance_m",
    "std_eps": "std_eps_m",
    "std_xi_r": "std_xi_r_rad",
}
_PREDICTED_KEYS = (
    "model",
    "initial_offset_m",
    "initial_heading_rad",
    "steer_lag_s",
    "control_period_s",
    "pose_noise",
    "entries",
)
_NOISE_KEYS = ("sigma_eps_m", "sigma_xi_rad", "correlation_time_s")
MODEL_WORDS = "linear loop, straight path, servo lag; noise: ZOH-sampled loop, discrete Lyapunov"


@dataclass(frozen=True)
class PoseNoise:
    """Localizer pose noise on the measured ε_G and ξ.

    Parameters
    ----------
    sigma_eps : float
        Standard deviation of the lateral error measurement [m].
    sigma_xi : float
        Standard deviation of the heading error measurement [rad].
    correlation_time : float
        0: white, one independent sample per control period (held); > 0: first-order
        Gauss–Markov n[k+1] = φ n[k] + √(1 − φ²) σ w[k], φ = exp(−T / correlation_time) [s].
    """

    sigma_eps: float = 0.0
    sigma_xi: float = 0.0
    correlation_time: float = 0.0

    def __post_init__(self):
        for name in ("sigma_eps", "sigma_xi", "correlation_time"):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and x >= 0):
                raise input_error("PoseNoise", name, x, "a finite number >= 0")

    @property
    def zero(self):
        return self.sigma_eps == 0 and self.sigma_xi == 0


@dataclass(frozen=True)
class ResponseThresholds:
    """The opt-in thresholds of ``tricycle check`` on the predicted response.

    Each bound is ``None`` (its criterion is not evaluated) or a number; the criteria are
    those of :data:`tricycle_workbench.design.criteria.CRITERIA` with ``opt_in`` set.

    Parameters
    ----------
    initial_offset : float
        Design offset e0 ≠ 0 [m] (switches on ``response_steer``).
    initial_heading : float
        ξ0 [rad].
    max_overshoot : float, optional
        Overshoot of ε_G as a fraction of |e0| [-].
    rate_headroom : float, optional
        Peak commanded |γ̇| ≤ headroom × steer_rate_max [-].
    max_settling_distance : float, optional
        2 % settling distance [m].
    max_noise_std : float, optional
        Std of ε_G under ``noise`` [m].
    noise : PoseNoise, optional
        Required with ``max_noise_std``.
    """

    initial_offset: float = 0.2
    initial_heading: float = 0.0
    max_overshoot: float | None = None
    rate_headroom: float | None = None
    max_settling_distance: float | None = None
    max_noise_std: float | None = None
    noise: "PoseNoise | None" = None

    def __post_init__(self):
        src = "response thresholds"
        e0 = require_number(self.initial_offset, src, "initial_offset")
        if e0 == 0:
            raise input_error(src, "initial_offset", e0, "an offset ≠ 0 [m]")
        h = require_number(self.initial_heading, src, "initial_heading")
        if abs(h) >= math.pi / 2:
            raise input_error(src, "initial_heading", h, "|ξ0| < π/2 [rad]")
        for name in ("max_overshoot", "rate_headroom", "max_settling_distance", "max_noise_std"):
            require_number(
                getattr(self, name),
                src,
                name,
                lo=0.0,
                lo_open=name != "max_overshoot",
                allow_none=True,
            )
        if self.max_noise_std is not None and (self.noise is None or self.noise.zero):
            raise input_error(src, "max_noise_std", self.max_noise_std, "a pose noise with it")


def _guide_offset(variant, wheelbase):
    return float(wheelbase) if guide_point_of(variant) == "C" else 0.0


def _open_matrices(v, wheelbase_plant, steer_lag):
    """Open plant with servo (..., n, n) and input column (n, 1); n = 4 with a lag, else 3."""
    v = np.asarray(v, dtype=float)
    n = 4 if steer_lag > 0 else 3
    A = np.zeros((*v.shape, n, n))
    A[..., 0, 1] = v
    A[..., 1, 2] = v / wheelbase_plant
    B = np.zeros((n, 1))
    if n == 4:
        A[..., 2, 3] = 1.0
        A[..., 3, 3] = -1.0 / steer_lag
        B[3, 0] = 1.0 / steer_lag
    else:
        B[2, 0] = 1.0
    return A, B


def closed_loop_matrices(variant, a, b, c, v, wheelbase, steer_lag=0.0, wheelbase_plant=None):
    """Closed loop ẋ = (A − B K) x in x = (ε_O, ξ, γ[, γ̇]), vectorised over entries.

    Parameters
    ----------
    variant : str
        Law variant ``"11"`` … ``"22"``.
    a, b, c : array_like
        Gains (``c`` None for the simple law).
    v : array_like
        Speeds [m/s].
    wheelbase : float
        Controller's wheelbase L [m].
    steer_lag : float
        Servo time constant τ [s] (0: the wheel's rate is the command).
    wheelbase_plant : float, optional
        Vehicle's wheelbase L′ [m]; default L.

    Returns
    -------
    Acl : ndarray (m, n, n)
    A, B : open loop (m, n, n), (n, 1)
    K : ndarray (m, n)
        The law's row, u = −K x (zero on γ̇: the law does not read the wheel's rate).
    """
    v = np.atleast_1d(np.asarray(v, dtype=float))
    lp = float(wheelbase if wheelbase_plant is None else wheelbase_plant)
    cc = None if c is None else np.broadcast_to(np.asarray(c, dtype=float), v.shape)
    K3 = feedback_row(
        variant,
        np.broadcast_to(np.asarray(a, dtype=float), v.shape),
        np.broadcast_to(np.asarray(b, dtype=float), v.shape),
        cc,
        v,
        float(wheelbase),
    )
    K3 = np.broadcast_to(K3, (*v.shape, 3))
    A, B = _open_matrices(v, lp, steer_lag)
    n = A.shape[-1]
    K = np.zeros((*v.shape, n))
    K[..., :3] = K3
    Acl = A - B[None, :, :] * K[..., None, :]
    return Acl, A, B, K


def _expm(M):
    """exp(M) of a batch of small matrices (..., n, n): scaling and squaring of a Taylor series.

    Each matrix is scaled by 2^-s_i to a 1-norm ≤ 1/4, where the degree-12 Taylor remainder is
    below 1e-16 relative, then squared s_i times (vectorised; scipy's expm loops per matrix).
    """
    shape, n = M.shape, M.shape[-1]
    M = M.reshape(-1, n, n)
    norm = np.max(np.sum(np.abs(M), axis=-2), axis=-1)
    s = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / 0.25))).astype(int)
    A = M / (2.0**s)[:, None, None]
    E = np.broadcast_to(np.eye(n), A.shape).copy()
    for k in range(12, 0, -1):  # Horner: I + A/1 (I + A/2 (I + … A/12))
        E = np.eye(n) + (A @ E) / k
    for k in range(int(s.max(initial=0))):
        sel = s > k
        E[sel] = E[sel] @ E[sel]
    return E.reshape(shape)


def _propagate(Acl, x0, horizon, steps):
    """Exact samples x(t_k), t_k = k horizon/steps, of ẋ = Acl x (batched): (m, steps+1, n).

    In blocks of B ≈ √steps samples: the powers Φ^j (j < B) of the step Φ = exp(Acl dt) and
    the block starts x(t_kB) = (Φ^B)^k x0, so that the Python loops run 2√steps times.
    """
    m, n = Acl.shape[0], Acl.shape[-1]
    dt = horizon / steps
    Phi = _expm(Acl * dt[:, None, None])
    B = math.isqrt(steps) + 1
    nb = -(-(steps + 1) // B)
    P = np.empty((m, B, n, n))
    P[:, 0] = np.eye(n)
    for j in range(1, B):
        P[:, j] = P[:, j - 1] @ Phi
    PB = P[:, B - 1] @ Phi
    starts = np.empty((m, nb, n))
    x = x0.copy()
    for k in range(nb):
        starts[:, k] = x
        x = np.einsum("mij,mj->mi", PB, x)
    X = np.einsum("mbij,mkj->mkbi", P, starts).reshape(m, nb * B, n)[:, : steps + 1]
    return X, dt


def _stable(Acl):
    return np.max(np.linalg.eigvals(Acl).real, axis=-1) < 0


def predict(
    variant,
    a,
    b,
    c,
    v,
    wheelbase,
    *,
    steer_lag=0.0,
    initial_offset=0.2,
    initial_heading=0.0,
    wheelbase_plant=None,
    noise=None,
    period=0.02,
    steps=None,
):
    """Predicted response metrics of entries, vectorised (see the module docstring).

    Parameters
    ----------
    variant, a, b, c, v, wheelbase, steer_lag, wheelbase_plant
        As :func:`closed_loop_matrices`.
    initial_offset : float
        e0 = ε_G(0) ≠ 0 [m].
    initial_heading : float
        ξ0 [rad] (γ(0) = 0, γ̇(0) = 0).
    noise : PoseNoise, optional
        Pose noise; ``None`` or zero: the std are 0.
    period : float
        Control period T [s] of the sampled loop the noise drives.
    steps : int, optional
        Samples of the horizon (default: enough to resolve the fastest pole, ≥ 4000).

    Returns
    -------
    dict of ndarray (m,)
        The keys of :data:`METRICS` (inf where an entry's loop is unstable), plus ``horizon``
        [s].
    """
    e0 = float(initial_offset)
    if not math.isfinite(e0) or e0 == 0:
        raise input_error(None, "initial_offset", initial_offset, "a finite offset ≠ 0 [m]")
    Acl, _, _, K = closed_loop_matrices(variant, a, b, c, v, wheelbase, steer_lag, wheelbase_plant)
    v = np.atleast_1d(np.asarray(v, dtype=float))
    m, n = Acl.shape[0], Acl.shape[-1]
    ell = _guide_offset(variant, wheelbase)
    eig = np.linalg.eigvals(Acl)
    stable = np.max(eig.real, axis=-1) < 0
    sigma = np.where(stable, np.min(-eig.real, axis=-1), 1.0)
    fastest = np.max(np.abs(eig), axis=-1)
    horizon = 14.0 / sigma
    if steps is None:
        steps = int(np.clip(np.max(horizon * fastest) * 8.0, 4000, 40000))
    x0 = np.zeros((m, n))
    x0[:, 0] = e0 - ell * float(initial_heading)
    x0[:, 1] = float(initial_heading)
    X, dt = _propagate(Acl, x0, horizon, steps)
    eps = X[..., 0] + ell * X[..., 1]
    u = -np.einsum("mkn,mn->mk", X, K)
    wheel = X[..., 3] if n == 4 else u
    out = {
        "peak_rate_cmd": np.max(np.abs(u), axis=1),
        "peak_rate_wheel": np.max(np.abs(wheel), axis=1),
        "peak_steer": np.max(np.abs(X[..., 2]), axis=1),
        "overshoot": np.maximum(0.0, -np.min(eps * math.copysign(1.0, e0), axis=1)) / abs(e0),
    }
    ae = np.abs(eps)
    out["error_distance"] = np.abs(v) * np.trapezoid(ae, dx=1.0, axis=1) * dt / abs(e0)
    band = SETTLING_BAND * abs(e0)
    outside = ae > band
    last = np.where(outside.any(axis=1), steps - np.argmax(outside[:, ::-1], axis=1), 0)
    # linear interpolation of the crossing between samples last−1 (outside) and last (inside)
    t_settle = np.zeros(m)
    for i in np.flatnonzero(last > 0):
        k = last[i]
        if k > steps:
            t_settle[i] = np.inf
            continue
        f0, f1 = ae[i, k - 1] - band, ae[i, k] - band
        frac = f0 / (f0 - f1) if f0 != f1 else 1.0
        t_settle[i] = (k - 1 + frac) * dt[i]
    out["settling_distance"] = np.abs(v) * t_settle
    std_e, std_x = noise_std(
        variant,
        a,
        b,
        c,
        v,
        wheelbase,
        noise,
        steer_lag=steer_lag,
        period=period,
        wheelbase_plant=wheelbase_plant,
    )
    out["std_eps"], out["std_xi_r"] = std_e, std_x
    for key in METRICS:
        out[key] = np.where(stable, out[key], np.inf)
    out["horizon"] = horizon
    return out


def _zoh_batch(A, B, period):
    m, n = A.shape[0], A.shape[-1]
    M = np.zeros((m, n + 1, n + 1))
    M[:, :n, :n] = A
    M[:, :n, n:] = B
    E = expm(M * period)
    return E[:, :n, :n], E[:, :n, n:]


def noise_std(
    variant, a, b, c, v, wheelbase, noise, *, steer_lag=0.0, period=0.02, wheelbase_plant=None
):
    """Steady-state std of ε_G [m] and ξ_r [rad] under pose noise, by a discrete Lyapunov equation.

    The law is sampled at T with a zero-order hold (the loop of ``check``'s sampled criteria):
    u[k] = −K x[k] − k_ε n_ε[k] − k_ξ n_ξ[k], with k_ε = K[0] (the ε_G coefficient) and
    k_ξ = K[1] − ℓ K[0] (the coefficient of every pose-derived heading term: ξ in (11), (12),
    ξ_r = ξ + γ in (13), (20), with γ from the encoder). Gauss–Markov noise is appended to the
    state. The std are those of the true ε_G and ξ_r at the sample instants.

    Returns
    -------
    std_eps, std_xi_r : ndarray (m,)
        0 for no noise, inf for an unstable sampled loop.
    """
    v = np.atleast_1d(np.asarray(v, dtype=float))
    m = v.size
    if noise is None or noise.zero:
        return np.zeros(m), np.zeros(m)
    _, A, B, K = closed_loop_matrices(variant, a, b, c, v, wheelbase, steer_lag, wheelbase_plant)
    n = A.shape[-1]
    ell = _guide_offset(variant, wheelbase)
    Phi, Gam = _zoh_batch(A, np.broadcast_to(B, (m, n, 1)), float(period))
    Acl = Phi - Gam * K[:, None, :]
    Kn = np.stack([K[:, 0], K[:, 1] - ell * K[:, 0]], axis=-1)  # (m, 2)
    Bn = -Gam * Kn[:, None, :]  # (m, n, 2)
    sig = np.array([noise.sigma_eps, noise.sigma_xi], dtype=float)
    ce = np.zeros(n)
    ce[0], ce[1] = 1.0, ell
    cx = np.zeros(n)
    cx[1], cx[2] = 1.0, 1.0
    std_e, std_x = np.full(m, np.inf), np.full(m, np.inf)
    tc = float(noise.correlation_time)
    phi = math.exp(-period / tc) if tc > 0 else 0.0
    for i in range(m):
        if tc > 0:
            F = np.zeros((n + 2, n + 2))
            F[:n, :n], F[:n, n:] = Acl[i], Bn[i]
            F[n:, n:] = phi * np.eye(2)
            G = np.zeros((n + 2, 2))
            G[n:, :] = np.diag(math.sqrt(1.0 - phi * phi) * sig)
            cols = n + 2
        else:
            F, G, cols = Acl[i], Bn[i] * sig[None, :], n
        if np.max(np.abs(np.linalg.eigvals(F))) >= 1.0:
            continue
        P = solve_discrete_lyapunov(F, G @ G.T)
        ce_i, cx_i = np.zeros(cols), np.zeros(cols)
        ce_i[:n], cx_i[:n] = ce, cx
        std_e[i] = math.sqrt(max(float(ce_i @ P @ ce_i), 0.0))
        std_x[i] = math.sqrt(max(float(cx_i @ P @ cx_i), 0.0))
    return std_e, std_x


def predict_table(table, robot, *, initial_offset=0.2, initial_heading=0.0, noise=None):
    """:func:`predict` for every moving entry of a gain table on a robot (plant L′ = the table's L).

    Returns
    -------
    dict of ndarray (n_entries,)
        As :func:`predict`; NaN at v = 0 entries.
    """
    v = np.asarray(table.speeds, dtype=float)
    moving = v != 0
    out = {k: np.full(v.size, np.nan) for k in (*METRICS, "horizon")}
    if np.any(moving):
        c = None if table.c is None else np.asarray(table.c)[moving]
        got = predict(
            table.variant,
            np.asarray(table.a)[moving],
            np.asarray(table.b)[moving],
            c,
            v[moving],
            table.wheelbase,
            steer_lag=float(robot.steer_lag),
            initial_offset=initial_offset,
            initial_heading=initial_heading,
            noise=noise,
            period=float(robot.control_period),
        )
        for k in out:
            out[k][moving] = got[k]
    return out


def predicted_record(table, robot, pred, *, initial_offset, initial_heading=0.0, noise=None):
    """The ``predicted`` object of a ``tricycle-gains/1`` table (JSON-ready).

    Parameters
    ----------
    table : GainTable
    robot : Robot
        Its servo lag and control period are recorded.
    pred : dict
        :func:`predict_table` of the table.
    initial_offset, initial_heading : float
        The design initial condition [m], [rad].
    noise : PoseNoise, optional

    Returns
    -------
    dict
    """
    noise = PoseNoise() if noise is None else noise
    entries = []
    for i, v in enumerate(np.asarray(table.speeds, dtype=float)):
        row = {"speed_mps": float(v)}
        for name, key in PREDICTED_FIELDS.items():
            x = float(pred[name][i])
            row[key] = x if math.isfinite(x) else None
        entries.append(row)
    return {
        "model": MODEL_WORDS,
        "initial_offset_m": float(initial_offset),
        "initial_heading_rad": float(initial_heading),
        "steer_lag_s": float(robot.steer_lag),
        "control_period_s": float(robot.control_period),
        "pose_noise": {
            "sigma_eps_m": float(noise.sigma_eps),
            "sigma_xi_rad": float(noise.sigma_xi),
            "correlation_time_s": float(noise.correlation_time),
        },
        "entries": entries,
    }


def check_predicted(obj, source, speeds):
    """Validate a table's ``predicted`` object (the loader's check); returns it unchanged.

    Every key known (no missing or unknown one), numbers finite (a metric may be null: an
    entry at v = 0 or an unstable one), one row per table entry at the same speed.
    """
    check_fields(obj, source, required=_PREDICTED_KEYS, where="predicted")
    if not isinstance(obj["model"], str):
        raise input_error(source, "predicted.model", obj["model"], "a string")
    e0 = require_number(obj["initial_offset_m"], source, "predicted.initial_offset_m")
    if e0 == 0:
        raise input_error(source, "predicted.initial_offset_m", e0, "an offset ≠ 0 [m]")
    require_number(obj["initial_heading_rad"], source, "predicted.initial_heading_rad")
    require_number(obj["steer_lag_s"], source, "predicted.steer_lag_s", lo=0.0)
    require_number(
        obj["control_period_s"], source, "predicted.control_period_s", lo=0.0, lo_open=True
    )
    check_fields(obj["pose_noise"], source, required=_NOISE_KEYS, where="predicted.pose_noise")
    for key in _NOISE_KEYS:
        require_number(obj["pose_noise"][key], source, f"predicted.pose_noise.{key}", lo=0.0)
    rows = obj["entries"]
    speeds = np.asarray(speeds, dtype=float)
    if not isinstance(rows, list) or len(rows) != speeds.size:
        raise input_error(
            source, "predicted.entries", rows, f"a list of {speeds.size} rows (one per entry)"
        )
    for i, row in enumerate(rows):
        where = f"predicted.entries[{i}]"
        check_fields(row, source, required=("speed_mps", *PREDICTED_FIELDS.values()), where=where)
        v = require_number(row["speed_mps"], source, f"{where}.speed_mps")
        if v != speeds[i]:
            raise input_error(source, f"{where}.speed_mps", v, f"{speeds[i]:g} (entries[{i}])")
        for key in PREDICTED_FIELDS.values():
            require_number(row[key], source, f"{where}.{key}", lo=0.0, allow_none=True)
    return obj


#: Numeric fields of an optimised table's ``design.optimize`` record (see design.optimize).
OPTIMIZE_RECORD_NUMBERS = (
    "initial_offset_m",
    "initial_heading_rad",
    "rate_headroom",
    "max_overshoot",
    "max_settling_distance_m",
    "min_damping",
    "delay_s",
    "wheelbase_tolerance",
    "noise_weight",
    "steer_rate_max_rad_s",
    "steer_max_rad",
    "steer_lag_s",
    "control_period_s",
)
#: The fields of :data:`OPTIMIZE_RECORD_NUMBERS` that may be null (no bound).
OPTIMIZE_RECORD_NULLABLE = ("max_overshoot", "max_settling_distance_m")
_OPTIMIZE_TEXT = ("objective", "method")


def check_optimize_record(obj, source):
    """Validate ``design.optimize`` of an optimised table; returns it unchanged.

    Required: ``objective`` and ``method`` (strings) and every field of
    :data:`OPTIMIZE_RECORD_NUMBERS` (finite numbers; those of
    :data:`OPTIMIZE_RECORD_NULLABLE` may be null: no bound), and ``pose_noise`` (as in
    ``predicted``).
    """
    where = "design.optimize"
    check_fields(
        obj,
        source,
        required=(*_OPTIMIZE_TEXT, *OPTIMIZE_RECORD_NUMBERS, "pose_noise"),
        where=where,
    )
    for key in _OPTIMIZE_TEXT:
        if not isinstance(obj[key], str):
            raise input_error(source, f"{where}.{key}", obj[key], "a string")
    for key in OPTIMIZE_RECORD_NUMBERS:
        require_number(
            obj[key], source, f"{where}.{key}", allow_none=key in OPTIMIZE_RECORD_NULLABLE
        )
    check_fields(obj["pose_noise"], source, required=_NOISE_KEYS, where=f"{where}.pose_noise")
    for key in _NOISE_KEYS:
        require_number(obj["pose_noise"][key], source, f"{where}.pose_noise.{key}", lo=0.0)
    return obj
