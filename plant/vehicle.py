"""The simulated vehicle: tricycle kinematics (SPEC §2) with steering and traction actuators.

Owns the vehicle state (:class:`VehicleState`), the exact arc motion for constant speed and
steering angle (:func:`arc_step`), and the time step of N vehicles at once (:func:`step`),
optionally returning the sub-step arcs (:class:`Trajectory`) so that the goniometer can find
beam crossings inside the step.

Actuators
---------
* Steering: the rate demand ``u_cmd`` is clipped to ±``steer_rate_max``; it drives the servo
  reference ``gamma_cmd``, clipped to ±``steer_max``. With ``steer_lag`` τ = 0 the wheel angle
  is the reference. With τ > 0 the wheel follows the reference as a first-order lag,
  integrated exactly over each sub-step for the (linear) reference ramp, and its own rate is
  clipped to ±``steer_rate_max`` (the motor saturates).
* Traction: the speed of C moves towards ``v_cmd`` at ≤ ``accel_max`` (instantly when
  ``None``).

Integration scheme
------------------
Each control step of length ``dt`` is cut into ``S`` sub-steps of length ``h`` (default
h ≤ 1 ms, a 1 kHz plant). On a sub-step the vehicle moves on the exact arc of
:func:`arc_step` with the *exact mean* speed over the sub-step and the steering angle at the
sub-step's midpoint. Because the path geometry for a constant γ depends only on the distance
travelled, the motion is exact whenever γ is constant (any speed profile); where γ varies
the scheme is the midpoint rule, of second order in h (``tests/test_vehicle.py`` measures
the convergence against ``scipy.integrate.solve_ivp`` at tight tolerance). The steering and
speed profiles are array operations over all sub-steps at once; the sub-step poses are one
compiled pass (:func:`_chain_arcs`: each arc, chained by running sums as ``np.cumsum`` adds).
"""

import functools
import math
from dataclasses import dataclass

import numpy as np

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.jit import kernel
from tricycle_workbench.plant import kinematics

__all__ = [
    "DEFAULT_PLANT_STEP",
    "Trajectory",
    "VehicleState",
    "arc",
    "arc_step",
    "initial_state",
    "step",
]

DEFAULT_PLANT_STEP = 1e-3
"""Longest sub-step used by :func:`step` when ``substeps`` is not given [s] (1 kHz plant)."""
_EPS = np.finfo(float).eps


def _sinc(x):
    """``np.sinc`` of floats: the same operations without its dispatch overhead."""
    y = np.pi * x
    y = np.where(y, y, _EPS)
    return np.sin(y) / y


def _clip(x, limit):
    """``np.clip(x, -limit, limit)``: the same values (NaN, signed zeros) without its overhead."""
    return np.minimum(limit, np.maximum(-limit, x))


@dataclass(frozen=True)
class VehicleState:
    """State of N vehicles (arrays of shape (N,)).

    Parameters
    ----------
    x, y : ndarray
        Position of O in the world frame [m].
    psi : ndarray
        Heading ψ of the chassis axis [rad], wrapped to [−π, π).
    gamma : ndarray
        Steering angle γ of the drive wheel [rad].
    gamma_cmd : ndarray
        Servo reference of the steering angle [rad] (equal to ``gamma`` without lag).
    v : ndarray
        Speed of C along the wheel's rolling direction [m/s].
    t : float
        Time [s] (common to all vehicles).
    """

    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    gamma: np.ndarray
    gamma_cmd: np.ndarray
    v: np.ndarray
    t: float = 0.0

    @property
    def n(self):
        """Number of vehicles N."""
        return self.x.shape[0]

    def point(self, offset):
        """World position of the chassis-axis point at ``offset`` ahead of O [m].

        Parameters
        ----------
        offset : float
            Distance from O along the chassis axis [m] (L for C, ``laser_offset`` for P).

        Returns
        -------
        tuple of ndarray
            ``(x, y)`` [m].
        """
        return kinematics.point_on_axis(self.x, self.y, self.psi, offset)


@dataclass(frozen=True)
class Trajectory:
    """The motion of N vehicles over one :func:`step`, as S consecutive exact arcs.

    On sub-step k (``t[k] <= t < t[k+1]``) vehicle j moves on the arc of :func:`arc_step`
    from the pose ``(x[k, j], y[k, j], psi[k, j])`` with constant ``gamma[k, j]`` and
    ``v[k, j]``; this is exactly the motion the simulator integrates.

    Parameters
    ----------
    t : ndarray, shape (S+1,)
        Sub-step boundary times [s].
    x, y, psi : ndarray, shape (S+1, N)
        Poses of O at the boundaries [m, m, rad] (ψ continuous, not wrapped).
    gamma, v : ndarray, shape (S, N)
        Steering angle [rad] and speed of C [m/s] of each sub-step's arc.
    wheelbase : float
        L [m].
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    gamma: np.ndarray
    v: np.ndarray
    wheelbase: float

    def pose_at(self, k, run, tau):
        """Pose of O at time ``t[k] + tau`` for vehicles ``run`` (vectorised).

        Parameters
        ----------
        k, run : array_like of int
            Sub-step and vehicle indices (same shape).
        tau : array_like
            Time into the sub-step [s], ``0 <= tau <= t[k+1] - t[k]``.

        Returns
        -------
        tuple of ndarray
            ``(x [m], y [m], psi [rad])`` (ψ not wrapped).
        """
        i = np.asarray(k) * self.x.shape[1] + run  # flat index: one gather per array
        return arc_step(
            self.x.take(i),
            self.y.take(i),
            self.psi.take(i),
            self.gamma.take(i),
            self.v.take(i),
            tau,
            self.wheelbase,
            wrap=False,
        )


def arc_step(x, y, psi, gamma, v, dt, wheelbase, wrap=True):
    """Exact motion of O for constant speed v and steering angle γ over ``dt`` (SPEC §2).

    O moves at ground speed v cos γ with yaw rate ω = (v/L) sin γ, i.e. on a circle of
    radius L / tan γ (a straight line for γ = 0). With Δψ = ω dt the displacement is the
    chord ``v cos γ dt · sin(Δψ/2)/(Δψ/2)`` in the direction ψ + Δψ/2; the ``sinc`` form
    is numerically stable for any small Δψ, including 0. Any sign of v (reverse) and of dt.

    Parameters
    ----------
    x, y : array_like
        Start position of O [m].
    psi : array_like
        Start heading [rad].
    gamma : array_like
        Steering angle [rad].
    v : array_like
        Speed of C [m/s].
    dt : array_like
        Duration [s].
    wheelbase : float
        L [m].
    wrap : bool
        Wrap the returned heading to [−π, π) (default) or leave it continuous.

    Returns
    -------
    tuple of ndarray
        ``(x [m], y [m], psi [rad])`` at the end.
    """
    ground, omega = kinematics.speed_and_yaw_rate(gamma, v, wheelbase)
    dpsi = omega * dt
    chord = ground * dt * _sinc(dpsi / (2.0 * np.pi))
    mid = psi + 0.5 * dpsi
    psi1 = psi + dpsi
    return x + chord * np.cos(mid), y + chord * np.sin(mid), wrap_angle(psi1) if wrap else psi1


@kernel
def arc(x, y, psi, gamma, v, dt, wheelbase):
    """:func:`arc_step` of one vehicle for compiled kernels (numba ``njit``; ψ not wrapped).

    The same operations in the same order as :func:`arc_step` (its ground speed v cos γ and
    yaw rate (v / L) sin γ from :mod:`~tricycle_workbench.plant.kinematics`, ``np.sinc``),
    so a kernel's pose is :func:`arc_step`'s bit for bit (``tests/test_vehicle.py``); numpy's
    own loops stay the faster way to evaluate it on arrays.
    """
    ground = v * math.cos(gamma)
    omega = v / wheelbase * math.sin(gamma)
    dpsi = omega * dt
    u = math.pi * (dpsi / (2.0 * math.pi))
    if u == 0.0:
        u = _EPS
    chord = ground * dt * (math.sin(u) / u)
    mid = psi + 0.5 * dpsi
    return x + chord * math.cos(mid), y + chord * math.sin(mid), psi + dpsi


def initial_state(x, y, psi, gamma, v=0.0, n=None, t=0.0):
    """Build a :class:`VehicleState` (servo at rest: ``gamma_cmd = gamma``).

    Parameters
    ----------
    x, y, psi, gamma, v : float or array_like
        Pose of O [m, m, rad], steering angle [rad], speed of C [m/s]; broadcast together.
    n : int, optional
        Number of vehicles; default: the broadcast size (at least 1).
    t : float
        Start time [s].

    Returns
    -------
    VehicleState
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, y, psi, gamma, v)))
    shape = arrays[0].shape
    if n is None:
        n = int(np.prod(shape)) if shape else 1
    out = []
    for name, a in zip(("x", "y", "psi", "gamma", "v"), arrays, strict=True):
        a = np.broadcast_to(a.reshape(-1) if a.ndim else a, (n,)).astype(float)
        if not np.all(np.isfinite(a)):
            raise input_error("initial_state", name, a, "finite numbers")
        out.append(a.copy())
    xs, ys, ps, gs, vs = out
    return VehicleState(xs, ys, wrap_angle(ps), gs, gs.copy(), vs, float(t))


@kernel
def _chain_arcs(gamma, v, x0, y0, psi0, h, wheelbase, x_b, y_b, psi_b):
    """The sub-step arcs of :func:`step` chained (S sub-steps × N vehicles), per element the
    operations of :func:`arc_step` and the running sums of ``np.cumsum`` along the sub-steps
    (each start pose added after the sum): ``x_b, y_b, psi_b`` (S+1, N) are written.

    ψ_{k+1} = ψ₀ + Σ Δψ, with Δψ = (v/L) sin γ h; the chord v cos γ h sinc(Δψ/2π) in the
    direction ψ_k + Δψ/2; ``gamma, v`` (S, N) are the midpoint angles and mean speeds.
    """
    n = x0.shape[0]
    sp, sx, sy = np.zeros(n), np.zeros(n), np.zeros(n)
    for j in range(n):
        x_b[0, j], y_b[0, j], psi_b[0, j] = x0[j], y0[j], psi0[j]
    for k in range(gamma.shape[0]):
        for j in range(n):
            ground = v[k, j] * math.cos(gamma[k, j])
            dpsi = v[k, j] / wheelbase * math.sin(gamma[k, j]) * h
            sp[j] = dpsi if k == 0 else sp[j] + dpsi
            u = math.pi * (dpsi / (2.0 * math.pi))  # _sinc
            if u == 0.0:
                u = _EPS
            chord = ground * h * (math.sin(u) / u)
            mid = psi_b[k, j] + 0.5 * dpsi
            cx, cy = chord * math.cos(mid), chord * math.sin(mid)
            sx[j] = cx if k == 0 else sx[j] + cx
            sy[j] = cy if k == 0 else sy[j] + cy
            psi_b[k + 1, j] = sp[j] + psi0[j]
            x_b[k + 1, j] = sx[j] + x0[j]
            y_b[k + 1, j] = sy[j] + y0[j]


def _speed_profile(v0, v_cmd, accel_max, tk):
    """Speed at times ``tk`` (S+1, 1) and its integral, for a ramp limited to ``accel_max``."""
    if accel_max is None:
        vb = np.broadcast_to(v_cmd, (tk.shape[0], v0.shape[0]))
        return vb, v_cmd * tk
    dv = v_cmd - v0
    t_reach = np.abs(dv) / accel_max
    slope = np.sign(dv) * accel_max
    tc = np.minimum(tk, t_reach)
    vb = v0 + slope * tc
    dist = v0 * tc + 0.5 * slope * tc * tc + v_cmd * (tk - tc)
    return vb, dist


@functools.lru_cache(maxsize=32)
def _time_grid(s_count, h):
    """Sub-step boundaries ``tk`` (S+1, 1) and midpoints (S, 1) into a step [s] (read-only)."""
    tk = (np.arange(s_count + 1) * h)[:, None]
    tmid = tk[:-1] + 0.5 * h
    tk.flags.writeable = tmid.flags.writeable = False
    return tk, tmid


@functools.lru_cache(maxsize=32)
def _lag_matrices(s_count, h, tau):
    """Powers of e^{-h/τ} for the closed-form solution of the lag recursion over S sub-steps."""
    e1 = math.exp(-h / tau)
    k = np.arange(s_count)
    expo = k[:, None] - k[None, :]
    conv = np.where(expo >= 0, e1 ** np.maximum(expo, 0), 0.0)  # (S, S) lower triangular
    return e1, math.exp(-0.5 * h / tau), conv, e1 ** (k + 1.0)


def _lagged_steering(robot, gamma0, ref_b, h):
    """First-order servo following the reference ramps ``ref_b`` (S+1, N), rate-limited.

    On each sub-step the reference is a ramp of slope r_k, for which the lag has the exact
    solution γ(τ') = ref_k + r_k (τ' − τ) + (γ_k − ref_k + r_k τ) e^{−τ'/τ}. The recursion
    over sub-steps is linear, so it is solved for all sub-steps at once; only if the wheel
    would turn faster than ``steer_rate_max`` somewhere is it redone sub-step by sub-step
    with the rate clipped.
    """
    tau = robot.steer_lag
    s_count = ref_b.shape[0] - 1
    e1, eh, conv, powers = _lag_matrices(s_count, h, tau)
    rk = (ref_b[1:] - ref_b[:-1]) / h  # np.diff(ref_b, axis=0) / h
    base = ref_b[:-1] - rk * tau
    c = (1.0 - e1) * base + rk * h
    gamma_b = np.empty_like(ref_b)
    gamma_b[0] = gamma0
    gamma_b[1:] = powers[:, None] * gamma0 + conv @ c
    gamma_mid = base + 0.5 * h * rk + (gamma_b[:-1] - base) * eh
    lim1 = robot.steer_rate_max * h * (1.0 + 1e-12)
    if (np.abs(gamma_b[1:] - gamma_b[:-1]) <= lim1).all() and (
        np.abs(gamma_mid - gamma_b[:-1]) <= 0.5 * lim1
    ).all():
        return gamma_b, gamma_mid
    lim1, limh = robot.steer_rate_max * h, robot.steer_rate_max * 0.5 * h
    g = gamma0
    for k in range(s_count):
        gm = base[k] + rk[k] * (0.5 * h) + (g - base[k]) * eh
        g1 = base[k] + rk[k] * h + (g - base[k]) * e1
        gamma_mid[k] = g + np.clip(gm - g, -limh, limh)
        g = g + np.clip(g1 - g, -lim1, lim1)
        gamma_b[k + 1] = g
    return gamma_b, gamma_mid


def step(robot, state, v_cmd, u_cmd, dt=None, substeps=None, return_trajectory=False):
    """Advance N vehicles by ``dt`` holding the commands (zero-order hold).

    Parameters
    ----------
    robot : Robot
        Geometry and actuator limits.
    state : VehicleState
        State at the start of the step.
    v_cmd : float or array_like (N,)
        Speed command for C [m/s], reached through the acceleration limit.
    u_cmd : float or array_like (N,)
        Steering-rate command [rad/s], through the rate limit, the angle limit and the servo.
    dt : float, optional
        Step [s]; default ``robot.control_period``.
    substeps : int, optional
        Number of sub-steps S; default ``ceil(dt / DEFAULT_PLANT_STEP)`` (1 kHz plant).
    return_trajectory : bool
        Also return the sub-step arcs as a :class:`Trajectory`.

    Returns
    -------
    VehicleState or (VehicleState, Trajectory)
        The state at ``t + dt`` (and the motion over the step).
    """
    if dt is None:
        dt = robot.control_period
    dt = float(dt)
    if not (dt > 0.0 and math.isfinite(dt)):
        raise input_error("step", "dt", dt, "a finite number > 0")
    if substeps is None:
        substeps = max(1, math.ceil(dt / DEFAULT_PLANT_STEP - 1e-9))
    s_count = int(substeps)
    if s_count < 1:
        raise input_error("step", "substeps", substeps, "an integer >= 1")
    n = state.n
    h = dt / s_count
    v_cmd, u_cmd = (np.asarray(a, dtype=float) for a in (v_cmd, u_cmd))
    if v_cmd.shape != (n,):
        v_cmd = np.broadcast_to(v_cmd, (n,))
    if u_cmd.shape != (n,):
        u_cmd = np.broadcast_to(u_cmd, (n,))
    u = _clip(u_cmd, robot.steer_rate_max)
    gmax = robot.steer_max
    tk, tmid = _time_grid(s_count, h)  # (S+1, 1) time into the step, (S, 1) midpoints

    # Steering: reference ramp clipped to the angle limit (closed form on the grid).
    ref0 = state.gamma_cmd
    ref_b = _clip(ref0 + u * tk, gmax)  # (S+1, N)
    if robot.steer_lag <= 0.0:
        gamma_b = ref_b
        gamma_mid = _clip(ref0 + u * tmid, gmax)
    else:
        gamma_b, gamma_mid = _lagged_steering(robot, state.gamma, ref_b, h)

    # Traction: exact mean speed of each sub-step.
    v_b, dist_b = _speed_profile(state.v, v_cmd, robot.accel_max, tk)
    v_mean = (dist_b[1:] - dist_b[:-1]) / h  # (S, N): np.diff(dist_b, axis=0) / h

    # Pose: exact arcs chained with cumulative sums.
    gamma_mid = np.ascontiguousarray(gamma_mid, dtype=float)
    v_mean = np.ascontiguousarray(v_mean, dtype=float)
    x_b, y_b, psi_b = (np.empty((s_count + 1, n)) for _ in range(3))
    _chain_arcs(
        gamma_mid, v_mean, *(np.ascontiguousarray(a, dtype=float) for a in (state.x, state.y,
        state.psi)), h, float(robot.wheelbase), x_b, y_b, psi_b,
    )  # fmt: skip

    new = VehicleState(
        x=x_b[-1].copy(),
        y=y_b[-1].copy(),
        psi=wrap_angle(psi_b[-1]),
        gamma=np.array(gamma_b[-1], dtype=float),
        gamma_cmd=np.array(ref_b[-1], dtype=float),
        v=np.array(v_b[-1], dtype=float),
        t=state.t + dt,
    )
    if not return_trajectory:
        return new
    traj = Trajectory(
        t=state.t + tk[:, 0],
        x=x_b,
        y=y_b,
        psi=psi_b,
        gamma=gamma_mid,
        v=v_mean,
        wheelbase=robot.wheelbase,
    )
    return new, traj
