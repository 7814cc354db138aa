"""Peer guidance laws (baselines): pure pursuit and Stanley, with their reverse variants, and
their fair tuning against our law.

Owns the peer controllers (:class:`PurePursuit`, :class:`Stanley`), their parameter
dataclasses, the fair-tuning fit (:func:`fair_params`), the peers' linearisation on a straight
line (:func:`peer_linear_coefficients`) and :func:`make_peer` (called by
:func:`tricycle_workbench.validation.controller_factory.make_controller`).

Both peers compute a steering-ANGLE demand γ_des (clipped to ±γ_max) and turn it into the
steering-RATE demand of the rate-commanded actuator through a proportional steering servo
``u = k_s (γ_des − γ_meas)`` followed by the same :func:`validation.controllers.saturate_rate`
as our law (rate limit, angle limit). They read the same inputs as our law (the localizer's
pose estimate and the encoders) and measure errors with the same
:func:`tricycle_workbench.validation.controllers.guide_errors` (SPEC §4.1 conventions).

Laws
----
Pure pursuit (guide O, the rear axle, forward and reverse): the goal is the path point at
arc length ``s_O + l_d`` in the direction of travel (beyond the end: on the end tangent);
with the goal at ``(x_g, y_g)`` in the chassis frame of O and ``l² = x_g² + y_g²``, the arc
through O tangent to the chassis axis has curvature ``2 y_g / l²`` whichever way the vehicle
moves, and ``tan γ = L κ`` (O moves along the chassis axis) gives
``γ_des = atan(2 L y_g / l²)``. In reverse the goal lies behind the vehicle. A front-axle
variant (guide C, forward only) uses C, the wheel direction ψ + γ and ``sin γ = L κ``.

Stanley forward (front axle C): ``γ_des = −ξ − atan(k ε_C / (v_soft + |v|))`` (heading error
ξ from C's projection, so that on an arc −ξ = γ_ref). Stanley in reverse: the rear-axle
feedback law of Samson / Paden et al. (2016), its usual counterpart for the rear axle:
``ω = v κ cos ξ/(1 − κ ε_O) − k_θ |v| ξ − k_e v sinc(ξ) ε_O`` and ``tan γ_des = L ω / v``,
i.e. ``γ_des = atan(L (κ cos ξ/(1 − κ ε_O) − k_θ sgn(v) ξ − k_e sinc(ξ) ε_O))`` (finite at
v = 0; sgn(v) is the path's direction of travel).

Fair tuning (documented method)
-------------------------------
Linearised on a straight line with the servo, every peer is a third-order loop of the
general-law form ``s³ + c₂ s² + c₁ s + c₀`` (:func:`peer_linear_coefficients`):

- pure pursuit O: ``c₂ = k_s``, ``c₁ = 2 k_s |v|/l_d``, ``c₀ = 2 k_s v²/l_d²``;
- pure pursuit C: ``c₂ = k_s (1 + 2L/l_d)``, ``c₁ = 2 k_s v (1/l_d + L/l_d²)``,
  ``c₀ = 2 k_s v²/l_d²``;
- Stanley front: with ``K = k/(v_soft + v)``: ``c₂ = k_s``, ``c₁ = k_s v (1/L + K)``,
  ``c₀ = k_s K v²/L`` (one pole near −v/L: the heading's zero dynamics);
- rear-axle law: ``c₂ = k_s``, ``c₁ = k_s k_θ |v|``, ``c₀ = k_s k_e v²``.

At every speed of our gain table, the peer's free parameters are chosen so that its linearised
closed-loop poles are as close as its structure allows to OUR law's closed-loop poles at that
speed (``GainTable.poles``, the simple law's zero-dynamics pole included): minimise
``Σ |p_peer − p_ours|² / |p_ours|²`` over the best pairing of the three poles (Nelder–Mead in
log-parameters, several starts). The rear-axle law has three parameters and matches exactly
(closed form). The resulting parameters are tabulated over |v| and interpolated on the
measured speed (held beyond the ends), so the look-ahead is "tuned for the speed": in the time
domain ``l_d ∝ |v|``, in the distance domain ``l_d`` is constant. Same actuator limits, same
inputs, same control period: the comparison is of structure, not of tuning effort.
"""

import itertools
import math
from dataclasses import dataclass

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.lazy import lazy_module
from tricycle_workbench.validation.controllers import ControlOutput, guide_errors, saturate_rate

optimize = lazy_module("scipy.optimize")

__all__ = [
    "PEER_KINDS",
    "PurePursuit",
    "PurePursuitParams",
    "RearAxleParams",
    "Stanley",
    "StanleyParams",
    "add_fitted_tunings",
    "fair_params",
    "fitted_tunings",
    "make_peer",
    "peer_linear_coefficients",
    "peer_poles",
]

PEER_KINDS = ("pure-pursuit", "stanley")
_SOURCE = "tricycle_workbench.validation.peers"


@dataclass(frozen=True)
class PurePursuitParams:
    """Pure-pursuit schedule over |v| (interpolated on the measured speed, held at the ends).

    Parameters
    ----------
    speeds : tuple of float
        |v| grid [m/s], ascending.
    lookahead : tuple of float
        Look-ahead distance l_d along the path [m].
    steer_gain : tuple of float
        Steering-servo gain k_s [1/s].
    fit_error : tuple of float
        RMS relative pole mismatch of the fair-tuning fit at each speed (0 = exact).
    """

    speeds: tuple
    lookahead: tuple
    steer_gain: tuple
    fit_error: tuple = ()


@dataclass(frozen=True)
class StanleyParams:
    """Front-axle Stanley schedule over |v|.

    Parameters
    ----------
    speeds : tuple of float
        |v| grid [m/s].
    gain : tuple of float
        Cross-track gain k [1/s].
    steer_gain : tuple of float
        Servo gain k_s [1/s].
    softening : float
        v_soft in ``atan(k ε / (v_soft + |v|))`` [m/s].
    fit_error : tuple of float
        As in :class:`PurePursuitParams`.
    """

    speeds: tuple
    gain: tuple
    steer_gain: tuple
    softening: float = 0.1
    fit_error: tuple = ()


@dataclass(frozen=True)
class RearAxleParams:
    """Rear-axle feedback law (Stanley's reverse counterpart) schedule over |v|.

    Parameters
    ----------
    speeds : tuple of float
        |v| grid [m/s].
    k_theta : tuple of float
        Heading gain k_θ [1/m].
    k_e : tuple of float
        Lateral gain k_e [1/m²].
    steer_gain : tuple of float
        Servo gain k_s [1/s].
    fit_error : tuple of float
        0 (exact match).
    """

    speeds: tuple
    k_theta: tuple
    k_e: tuple
    steer_gain: tuple
    fit_error: tuple = ()


def peer_linear_coefficients(law, p1, p2, p3, v, wheelbase, softening=0.1):
    """Straight-line linearised closed loop of a peer with its servo: ``[1, c₂, c₁, c₀]``.

    Parameters
    ----------
    law : {"pp-O", "pp-C", "stanley-C", "rear-O"}
    p1, p2, p3 : array_like
        pp: (l_d, k_s, unused); stanley: (k, k_s, unused); rear: (k_θ, k_e, k_s).
    v : array_like
        Speed [m/s].
    wheelbase : float
        L [m].
    softening : float
        Stanley's v_soft [m/s].

    Returns
    -------
    ndarray (..., 4)
    """
    v = np.asarray(v, dtype=float)
    L = wheelbase
    av = np.abs(v)
    if law == "pp-O":
        ld, ks = p1, p2
        c = (ks, 2 * ks * av / ld, 2 * ks * v**2 / ld**2)
    elif law == "pp-C":
        ld, ks = p1, p2
        c = (ks * (1 + 2 * L / ld), 2 * ks * v * (1 / ld + L / ld**2), 2 * ks * v**2 / ld**2)
    elif law == "stanley-C":
        k, ks = p1, p2
        K = k / (softening + av)
        c = (ks, ks * v * (1 / L + K), ks * K * v**2 / L)
    elif law == "rear-O":
        kt, ke, ks = p1, p2, p3
        c = (ks, ks * kt * av, ks * ke * v**2)
    else:
        raise input_error(_SOURCE, "law", law, "pp-O, pp-C, stanley-C or rear-O")
    if all(np.ndim(x) == 0 for x in c) and v.ndim == 0:  # one design (the fit's cost)
        return np.array([1.0, *c], dtype=float)
    arrs = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (*c, v)))
    return np.stack([np.ones(arrs[0].shape), arrs[0], arrs[1], arrs[2]], axis=-1)


def peer_poles(law, p1, p2, p3, v, wheelbase, softening=0.1):
    """Roots of :func:`peer_linear_coefficients` [1/s], shape (..., 3)."""
    co = peer_linear_coefficients(law, p1, p2, p3, v, wheelbase, softening)
    comp = np.zeros((*co.shape[:-1], 3, 3))
    comp[..., 0, :] = -co[..., 1:]
    comp[..., 1, 0] = comp[..., 2, 1] = 1.0
    return np.linalg.eigvals(comp)


#: The six orderings of three poles, one per row.
_PERMS = np.array(list(itertools.permutations(range(3))), dtype=np.intp)


def _mismatch(p, q):
    """Relative squared distance of poles ``p`` from ``q`` under their best pairing."""
    scale = np.maximum(np.abs(q), 1e-9)
    return float(np.min(np.sum(np.abs(p[_PERMS] - q) ** 2 / scale**2, axis=1)))


def _fit(law, target, v, wheelbase, softening):
    """Best (p1, p2) of a two-parameter peer for the target poles at speed v."""

    def cost(z):
        p1, p2 = np.exp(z)
        return _mismatch(peer_poles(law, p1, p2, 0.0, v, wheelbase, softening), target)

    c2 = float(np.sum(-target.real))
    best = None
    for s1 in (0.3, 1.0, 3.0):
        for s2 in (0.5, 1.0, 2.0):
            p1_0 = s1 * abs(v) if law.startswith("pp") else s1
            z0 = np.log([max(p1_0, 1e-3), max(s2 * c2, 1e-3)])
            r = optimize.minimize(cost, z0, method="Nelder-Mead",
                         options={"xatol": 1e-9, "fatol": 1e-14, "maxiter": 4000})  # fmt: skip
            if best is None or r.fun < best.fun:
                best = r
    p1, p2 = np.exp(best.x)
    return float(p1), float(p2), math.sqrt(best.fun / 3.0)


def _table_targets(table):
    speeds = np.asarray(table.speeds, dtype=float)
    poles = np.asarray(table.poles, dtype=complex)
    keep = np.abs(speeds) > 1e-9
    return speeds[keep], poles[keep]


def fair_params(kind, table, robot, *, guide_point=None, reverse=False, softening=0.1):
    """Fair tuning of a peer against our gain table (see module docstring).

    Parameters
    ----------
    kind : {"pure-pursuit", "stanley"}
    table : tricycle_workbench.design.gains.GainTable
        Our law's table; its closed-loop poles at each speed of the travel direction are the
        targets.
    robot : tricycle_workbench.plant.robot.Robot
        Its wheelbase is the peer's L.
    guide_point : {"C", "O"}, optional
        Pure pursuit: "O" (default) or "C" (forward only). Stanley: "C" forward, "O" = the
        rear-axle law.
    reverse : bool
        Travel direction.
    softening : float
        Stanley's v_soft [m/s].

    Returns
    -------
    PurePursuitParams or StanleyParams or RearAxleParams
    """
    law = _peer_law(kind, guide_point, reverse)
    speeds, poles = _table_targets(table)
    key = (
        law, speeds.tobytes(), poles.tobytes(), table.mode, bool(reverse), float(softening),
        float(robot.wheelbase),
    )  # fmt: skip
    params = _FITS.get(key)
    if params is None:
        params = _fair_fit(*key)
        add_fitted_tunings({key: params})
    return params


#: Fair tunings fitted (or received) by this process, oldest first: the fit's arguments ->
#: its parameters (at most ``_MAX_FITS``). Forked processes inherit them.
_FITS = {}
_MAX_FITS = 64


def fitted_tunings():
    """The fair tunings this process holds: ``{key: params}`` (a copy).

    With :func:`add_fitted_tunings`, a process pool can fit the peers in parallel and hand
    the results back (:func:`validation.campaign.run_campaign` does, before its workers fork).
    """
    return dict(_FITS)


def add_fitted_tunings(entries):
    """Keep fair tunings fitted elsewhere (``entries`` as from :func:`fitted_tunings`); the
    oldest are dropped beyond 64."""
    _FITS.update(entries)
    while len(_FITS) > _MAX_FITS:
        del _FITS[next(iter(_FITS))]


def _fair_fit(law, speeds_bytes, poles_bytes, mode, reverse, softening, wheelbase):
    speeds = np.frombuffer(speeds_bytes, dtype=float)
    poles = np.frombuffer(poles_bytes, dtype=complex).reshape(speeds.size, 3)
    sign = -1.0 if reverse else 1.0
    sel = sign * speeds > 0
    if not np.any(sel):
        raise input_error(
            _SOURCE,
            "gains",
            f"{mode} table with speeds {speeds.min():g}…{speeds.max():g} m/s",
            f"entries with {'v < 0' if reverse else 'v > 0'} to tune the peer against",
        )
    speeds, poles = speeds[sel], poles[sel]
    order = np.argsort(np.abs(speeds))
    speeds, poles = speeds[order], poles[order]
    L = wheelbase
    if law == "rear-O":
        co = np.real(
            np.stack(
                [-poles.sum(-1), (poles[:, [0, 0, 1]] * poles[:, [1, 2, 2]]).sum(-1),
                 -poles.prod(-1)], axis=-1,
            )
        )  # fmt: skip
        ks = co[:, 0]
        return RearAxleParams(
            tuple(np.abs(speeds)),
            tuple(co[:, 1] / (ks * np.abs(speeds))),
            tuple(co[:, 2] / (ks * speeds**2)),
            tuple(ks),
            tuple(np.zeros(speeds.size)),
        )
    fits = [_fit(law, poles[i], speeds[i], L, softening) for i in range(speeds.size)]
    p1, p2, err = (tuple(f[j] for f in fits) for j in range(3))
    if law.startswith("pp"):
        return PurePursuitParams(tuple(np.abs(speeds)), p1, p2, err)
    return StanleyParams(tuple(np.abs(speeds)), p1, p2, softening, err)


def _peer_law(kind, guide_point, reverse):
    if kind == "pure-pursuit":
        gp = guide_point or "O"
        if gp == "C" and reverse:
            raise input_error(_SOURCE, "guide_point", "C", '"O" for pure pursuit in reverse')
        if gp not in ("C", "O"):
            raise input_error(_SOURCE, "guide_point", gp, '"C" or "O"')
        return "pp-" + gp
    if kind == "stanley":
        gp = guide_point or ("O" if reverse else "C")
        if gp == "C" and reverse:
            raise input_error(
                _SOURCE, "guide_point", "C", '"O" (the rear-axle law) for Stanley in reverse'
            )
        if gp not in ("C", "O"):
            raise input_error(_SOURCE, "guide_point", gp, '"C" or "O"')
        return "stanley-C" if gp == "C" else "rear-O"
    raise input_error(_SOURCE, "kind", kind, "pure-pursuit or stanley")


class _Peer:
    """Shared plumbing: projection hints, servo conversion, outputs."""

    end_tolerance = 0.005

    def __init__(self, path, robot, params, law, name):
        self.path = path
        self.robot = robot
        self.params = params
        self.law = law
        self.guide_point = law[-1]
        self.offset = robot.wheelbase if self.guide_point == "C" else 0.0
        self.direction = -1.0 if path.reverse else 1.0
        self.name = name
        self._hint = None
        self._tables = {}  # parameter name -> (speeds, values) arrays for np.interp
        self._end_heading = {}  # shape -> heading at the path's end, as path.heading gives it

    def _gain(self, name, v):
        """Parameter ``name`` of ``params`` interpolated linearly at the speeds |v|."""
        table = self._tables.get(name)
        if table is None:
            table = self._tables[name] = (
                np.asarray(self.params.speeds),
                np.asarray(getattr(self.params, name)),
            )
        return np.interp(np.abs(v), *table)

    def reset(self, n):
        """Forget projection hints (a new batch of ``n`` runs)."""
        self._hint = None

    def _finish(self, e, gamma_des, g, ks):
        gmax = self.robot.steer_max
        gamma_des = np.clip(gamma_des, -gmax, gmax)
        u, sat = saturate_rate(ks * (gamma_des - g), g, self.robot)
        done = e.s >= self.path.length - self.end_tolerance
        return ControlOutput(u, e.lateral, e.xi, e.xi + g, e.s, done, sat)

    def _errors(self, x, y, psi):
        e = guide_errors(self.path, x, y, psi, self.offset, s_hint=self._hint)
        self._hint = e.s
        return e

    def _goal(self, s, ld):
        """Goal point at s + l_d along the travel direction (end tangent beyond the end)."""
        length = self.path.length
        sg = s + ld
        inside = np.minimum(sg, length)
        gx, gy = self.path.point(inside)
        beyond = np.maximum(sg - length, 0.0)
        shape = np.shape(s)
        th_end = self._end_heading.get(shape)
        if th_end is None:
            th_end = self._end_heading[shape] = self.path.heading(np.full(shape, length))
        return gx + beyond * np.cos(th_end), gy + beyond * np.sin(th_end)


class PurePursuit(_Peer):
    """Pure pursuit (rear axle O in both directions, or front axle C forward)."""

    def command(self, t, x_hat, y_hat, psi_hat, gamma_meas, v_meas):
        """One period's steering-rate demand (see module docstring)."""
        g = np.asarray(gamma_meas, dtype=float)
        psi = np.asarray(psi_hat, dtype=float)
        e = self._errors(x_hat, y_hat, psi)
        ld = self._gain("lookahead", v_meas)
        ks = self._gain("steer_gain", v_meas)
        gx, gy = self._goal(e.s, ld)
        dx, dy = gx - e.x, gy - e.y
        # frame of the pursuing point's velocity: chassis axis (O) or wheel direction (C)
        ang = psi if self.guide_point == "O" else psi + g
        yg = -np.sin(ang) * dx + np.cos(ang) * dy
        l2 = np.maximum(dx * dx + dy * dy, 1e-9)
        curv = 2.0 * yg / l2
        L = self.robot.wheelbase
        if self.guide_point == "O":
            gamma_des = np.arctan(L * curv)
        else:
            gamma_des = np.arcsin(np.clip(L * curv, -1.0, 1.0))
        return self._finish(e, gamma_des, g, ks)


class Stanley(_Peer):
    """Stanley front-axle law (forward) / rear-axle feedback law (reverse or guide O)."""

    def command(self, t, x_hat, y_hat, psi_hat, gamma_meas, v_meas):
        """One period's steering-rate demand (see module docstring)."""
        g = np.asarray(gamma_meas, dtype=float)
        v = np.asarray(v_meas, dtype=float)
        e = self._errors(x_hat, y_hat, psi_hat)
        ks = self._gain("steer_gain", v)
        eps, xi = e.lateral, e.xi
        if self.law == "stanley-C":
            k = self._gain("gain", v)
            gamma_des = -xi - np.arctan(k * eps / (self.params.softening + np.abs(v)))
        else:
            kt = self._gain("k_theta", v)
            ke = self._gain("k_e", v)
            sinc = np.sinc(xi / np.pi)  # sin ξ / ξ
            ff = e.kappa * np.cos(xi) / (1.0 - e.kappa * eps)
            gamma_des = np.arctan(
                self.robot.wheelbase * (ff - kt * self.direction * xi - ke * sinc * eps)
            )
        return self._finish(e, gamma_des, g, ks)


def make_peer(kind, path, robot, *, gains=None, guide_point=None, params=None):
    """Build a peer controller; ``params=None`` runs :func:`fair_params` on ``gains``.

    Parameters
    ----------
    kind : {"pure-pursuit", "stanley"}
    path : tricycle_workbench.plant.paths.Path
    robot : tricycle_workbench.plant.robot.Robot
    gains : tricycle_workbench.design.gains.GainTable, optional
        Our law's table (needed when ``params`` is None).
    guide_point : {"C", "O"}, optional
        Default: ``path.guide_point`` (the point the path is meant for), else pure pursuit
        "O" and Stanley "C" forward / "O" reverse. See :func:`fair_params`.
    params : PurePursuitParams or StanleyParams or RearAxleParams, optional

    Returns
    -------
    PurePursuit or Stanley
    """
    if guide_point is None:
        guide_point = getattr(path, "guide_point", None)  # guide the point the path is for
    law = _peer_law(kind, guide_point, path.reverse)
    expected = {"pp-O": PurePursuitParams, "pp-C": PurePursuitParams,
                "stanley-C": StanleyParams, "rear-O": RearAxleParams}[law]  # fmt: skip
    if params is None:
        if gains is None:
            raise input_error(_SOURCE, "gains", None, "a gain table to tune the peer against")
        params = fair_params(kind, gains, robot, guide_point=law[-1], reverse=path.reverse)
    if not isinstance(params, expected):
        raise input_error(_SOURCE, "params", type(params).__name__, expected.__name__)
    cls = PurePursuit if kind == "pure-pursuit" else Stanley
    names = {"pp-O": "pure-pursuit", "pp-C": "pure-pursuit-C", "stanley-C": "stanley",
             "rear-O": "stanley-rear-axle"}  # fmt: skip
    return cls(path, robot, params, law, names[law])
