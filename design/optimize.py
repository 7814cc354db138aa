"""Gains that minimise the error distance under actuator limits: an NLP in CasADi + Ipopt (#13).

Owns ``tricycle tune --optimize``: for every speed entry of a general-law table (or a simple-law
cruise table: its two gains, the pair of s² + b s + a v, the zero-dynamics pole −v/L fixed), the
closed-loop poles that minimise the error distance J = (1/|e0|) ∫|ε_G||v| dt (plus, with a noise
weight w, w · std(ε_G)/|e0| under localizer pose noise) from the design initial
condition (ε_G, ξ, γ) = (e0, ξ0, 0), in the loop ``tricycle check`` evaluates (the integrator
chain with the steering-servo lag τ, see :mod:`tricycle_workbench.design.response`), subject to

- peak commanded steering rate |u| ≤ headroom × steer_rate_max and peak |γ| ≤ steer_max along
  the response, discretised INSIDE the NLP: multiple shooting with a CasADi ``rk`` integrator
  (states of every node are NLP variables, continuity constraints between them), |ε_G| as
  p_k + n_k of its parts ε_G,k = p_k − n_k, p, n ≥ 0, so that the problem stays smooth; the
  angle is a bound on the node states;
- overshoot of ε_G ≤ max_overshoot |e0| at every node (a bound on n_k, or p_k when e0 < 0);
  optionally |ε_G| ≤ 2 % |e0| at every node after max_settling_distance / |v| (the settling
  distance as a band constraint);
- damping ≥ min_damping of every closed-loop pole: the characteristic quartic with the lag,
  τ s⁴ + s³ + p2 s² + p1 s + p0, is parametrised as τ (s² + α1 s + β1)(s² + α2 s + β2) with
  α1 + α2 = 1/τ (its s³ coefficient), α, β > 0 — so Routh–Hurwitz holds by construction — and
  ζ ≥ ζ_min of each factor is the smooth α² ≥ 4 ζ_min² β;
- the simple law: its row K = (a, b + a L, b + v/L) adds the equality
  k_ξ = (k_γ − v/L) + k_ε L on the same parametrisation;
- the noise term: std(ε_G) of the ZOH-sampled loop (as
  :func:`~tricycle_workbench.design.response.noise_std`) by a discrete Lyapunov equation
  solved as a linear system in the CasADi graph (:func:`_noise_std_expr`);
- each constraint as ``check`` evaluates it: after every solve the entry is evaluated exactly
  (:func:`design.response.predict` on a long horizon; check's
  :class:`~tricycle_workbench.design.robustness.LoopModel` with the plant wheelbase over
  L(1 ± tolerance), the ZOH-sampled loop, and the pose-only delay margin), and a constraint
  that the exact evaluation violates is tightened (damping target raised by the deficit,
  sampled bounds scaled, a cap on p0 for the delay margin) and the NLP re-solved.

The objective is J, not the settling distance (a minimum-settling design puts an undershoot on
the 2 % band, where the settling distance is discontinuous in the gains). Every entry is
warm-started from its neighbour (and solved from a coarse grid's best designs too, see
:func:`optimize_entries`). An infeasible specification raises :class:`Infeasible` naming
the constraint and the best value reachable for it.
"""

import dataclasses
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.design.derivation import feedback_row, guide_point_of, law_of
from tricycle_workbench.design.gains import POLE_UNITS, GainTable, _resolve_variant
from tricycle_workbench.design.placement import poles_of_gains
from tricycle_workbench.design.response import PoseNoise, _open_matrices, _zoh_batch, predict
from tricycle_workbench.design.robustness import LoopModel

__all__ = ["EntryResult", "Infeasible", "OptimizeSpec", "optimize_entries", "optimize_table"]

_BAND = 0.02
_BIG = 1e6
_SQUARINGS = 7  # the shooting interval is 2^7 RK4 steps
_REFINE = 2  # iterative-refinement steps of the NLP's Lyapunov solve


class Infeasible(TricycleInputError):
    """The specification cannot be met: ``constraint`` and the ``best`` value reachable."""

    def __init__(self, message, constraint, best=None, speed=None):
        super().__init__(message)
        self.constraint = constraint
        self.best = best
        self.speed = speed


@dataclass(frozen=True)
class OptimizeSpec:
    """What ``tune --optimize`` optimises, and under which constraints.

    Parameters
    ----------
    initial_offset : float
        e0 ≠ 0 [m].
    initial_heading : float
        ξ0 [rad].
    rate_headroom : float
        Peak commanded |γ̇| ≤ headroom × steer_rate_max (0 < headroom).
    max_overshoot : float or None
        Overshoot of ε_G / |e0| (None: no bound).
    max_settling_distance : float or None
        2 % settling distance bound [m] (None: no bound).
    min_damping : float
        ζ_min of every closed-loop pole, nominal, under the wheelbase tolerance and sampled.
    delay : float
        Pose-only delay margin [s].
    wheelbase_tolerance : float
        L′ ∈ L(1 ± tol) for the damping requirement.
    noise_weight : float
        w ≥ 0 [m]: the cost is J + w · std(ε_G) / |e0|, the std caused by ``noise`` in the
        ZOH-sampled loop (:func:`~tricycle_workbench.design.response.noise_std`), computed in
        the NLP by a discrete Lyapunov equation; 0: J alone.
    noise : PoseNoise or None
        The pose noise of the noise term (required, non-zero, with ``noise_weight`` > 0);
        recorded, and used for the predicted std.
    nodes : int
        Shooting intervals of the discretised response.
    schedule_margin : float
        The entries meet the overshoot and settling bounds with this relative margin, so that
        the gains interpolated between two entries at the bound still meet it (``check``
        evaluates the schedule too; entries are added where it still fails).
    """

    initial_offset: float = 0.2
    initial_heading: float = 0.0
    rate_headroom: float = 0.8
    max_overshoot: float | None = None
    max_settling_distance: float | None = None
    min_damping: float = 0.4
    delay: float = 0.02
    wheelbase_tolerance: float = 0.02
    noise_weight: float = 0.0
    noise: PoseNoise | None = field(default=None)
    nodes: int = 100
    schedule_margin: float = 0.02

    def __post_init__(self):
        src = "optimize"
        e0 = self.initial_offset
        if not (isinstance(e0, (int, float)) and math.isfinite(e0) and e0 != 0):
            raise input_error(src, "initial_offset", e0, "a finite offset ≠ 0 [m]")
        for name, lo in (("rate_headroom", 0.0), ("min_damping", -1.0), ("delay", -1e-300)):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and x > lo):
                raise input_error(src, name, x, f"a finite number > {lo:g}")
        if self.min_damping >= 1.0:
            raise input_error(src, "min_damping", self.min_damping, "a damping ratio < 1")
        for name in ("max_overshoot", "max_settling_distance"):
            x = getattr(self, name)
            if x is not None and not (math.isfinite(x) and x >= 0):
                raise input_error(src, name, x, "a finite number >= 0")
        w = self.noise_weight
        if not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0):
            raise input_error(src, "noise_weight", w, "a finite weight >= 0 [m]")
        if w > 0 and (self.noise is None or self.noise.zero):
            raise input_error(src, "noise_weight", w, "a non-zero pose noise with it")

    @classmethod
    def from_record(cls, rec):
        """The spec of a table's ``design.optimize`` record (see :meth:`record`)."""
        noise = rec["pose_noise"]
        return cls(
            initial_offset=rec["initial_offset_m"],
            initial_heading=rec["initial_heading_rad"],
            rate_headroom=rec["rate_headroom"],
            max_overshoot=rec["max_overshoot"],
            max_settling_distance=rec["max_settling_distance_m"],
            min_damping=rec["min_damping"],
            delay=rec["delay_s"],
            wheelbase_tolerance=rec["wheelbase_tolerance"],
            noise_weight=rec["noise_weight"],
            noise=PoseNoise(
                noise["sigma_eps_m"], noise["sigma_xi_rad"], noise["correlation_time_s"]
            ),
        )

    def record(self, robot):
        """The ``design.optimize`` record of the table (JSON-ready)."""
        noise = self.noise or PoseNoise()
        return {
            "objective": (
                "error_distance"
                if self.noise_weight == 0
                else "error_distance + noise_weight * std_eps / |initial_offset|"
            ),
            "method": "casadi ipopt, multiple shooting (rk integrator), exact re-check",
            "initial_offset_m": float(self.initial_offset),
            "initial_heading_rad": float(self.initial_heading),
            "rate_headroom": float(self.rate_headroom),
            "max_overshoot": None if self.max_overshoot is None else float(self.max_overshoot),
            "max_settling_distance_m": (
                None if self.max_settling_distance is None else float(self.max_settling_distance)
            ),
            "min_damping": float(self.min_damping),
            "delay_s": float(self.delay),
            "wheelbase_tolerance": float(self.wheelbase_tolerance),
            "noise_weight": float(self.noise_weight),
            "steer_rate_max_rad_s": float(robot.steer_rate_max),
            "steer_max_rad": float(robot.steer_max),
            "steer_lag_s": float(robot.steer_lag),
            "control_period_s": float(robot.control_period),
            "pose_noise": {
                "sigma_eps_m": float(noise.sigma_eps),
                "sigma_xi_rad": float(noise.sigma_xi),
                "correlation_time_s": float(noise.correlation_time),
            },
        }


@dataclass(frozen=True)
class EntryResult:
    """The optimum at one speed."""

    speed: float
    a: float
    b: float
    c: float
    poles: np.ndarray
    zeta: float
    cost: float
    active: tuple
    metrics: dict
    solves: int


# ---------------------------------------------------------------------------------------------
# the NLP, built once per (nodes, lag) and re-solved with parameters
# ---------------------------------------------------------------------------------------------
_P_NAMES = ("v", "L", "ell", "e0", "xi0", "dt", "u_max", "band", "zeta2", "logp0cap")


def _coefficients(theta, tau):
    """(p2, p1, p0) and the factors' (α1, β1, α2, β2) of the parameters θ (CasADi or numpy)."""
    exp = ca.exp if isinstance(theta, (ca.SX, ca.MX)) else np.exp
    if tau > 0:
        f = 1.0 / (1.0 + exp(-theta[0]))
        a1, a2 = f / tau, (1.0 - f) / tau
        b1, b2 = exp(theta[1]), exp(theta[2])
        p2 = tau * (b1 + b2 + a1 * a2)
        p1 = tau * (a1 * b2 + a2 * b1)
        p0 = tau * b1 * b2
    else:  # (s + λ)(s² + α s + β): the λ factor as α1 with β1 = 0 (real pole, ζ = 1)
        a1, a2, b2 = exp(theta[0]), exp(theta[1]), exp(theta[2])
        b1 = 0.0 * a1
        p2, p1, p0 = a1 + a2, a1 * a2 + b2, a1 * b2
    return (p2, p1, p0), (a1, b1, a2, b2)


def _theta_of(p, tau):
    """θ whose coefficients are (closest to) p = (p2, p1, p0), for warm starts."""
    if tau > 0:
        roots = np.roots([tau, 1.0, p[0], p[1], p[2]]) * 1.0
    else:
        roots = np.roots([1.0, p[0], p[1], p[2]])
    roots = roots[np.argsort(-np.abs(roots.imag))]  # complex first
    if tau > 0:
        pairs, rest = [], list(roots)
        while rest:
            x = rest.pop(0)
            if abs(x.imag) > 1e-12:
                k = int(np.argmin([abs(y - np.conj(x)) for y in rest]))
                y = rest.pop(k)
            else:
                reals = [y for y in rest if abs(y.imag) <= 1e-12]
                y = max(reals, key=lambda z: z.real) if reals else rest[0]
                rest.remove(y)
            pairs.append((-(x + y).real, (x * y).real))
        (a1, b1), (_, b2) = sorted(pairs)
        f = min(max(a1 * tau, 1e-6), 1 - 1e-6)
        return np.array([math.log(f / (1 - f)), math.log(max(b1, 1e-9)), math.log(max(b2, 1e-9))])
    real = roots[np.abs(roots.imag) <= 1e-12]
    lam = -float(np.min(real.real)) if real.size else 1.0
    q = np.polydiv([1.0, p[0], p[1], p[2]], [1.0, lam])[0]
    return np.log(np.maximum([lam, q[1], q[2]], 1e-9))


class _Problem:
    """The parametric NLP of one entry (guide point ℓ), built once per problem shape.

    The shape: τ, nodes, the settling mask, the noise term (None, "white" or "gauss-markov";
    its parameters: the open loop's ZOH map, the noise and the weight) and the simple law's
    equality on the row.

    Every quantity that changes between entries and re-solves (speed, wheelbase, guide offset,
    initial condition, interval length, limits, damping target, delay cap, the settling mask) is
    a parameter (the steering-angle and overshoot limits: bounds on the variables, set per
    solve), so one Ipopt instance serves the whole table (two: a cold and a warm-start one). The
    interval map is a CasADi ``rk`` integrator step of length dt / 2^m composed m times
    (squared), so its accuracy does not depend on the interval length; because the loop is
    linear the map is a matrix W = Φ(θ) that is an NLP variable of its own (W − Φ(θ) = 0): the
    shooting constraints X_k+1 = W X_k are then bilinear and the derivatives of Φ appear once,
    not once per node.
    """

    def __init__(self, tau, nodes, settling, noise=None, simple=False):
        self.tau, self.N = float(tau), int(nodes)
        N, nx = self.N, 4 if tau > 0 else 3
        theta = ca.SX.sym("theta", 3)
        P = ca.SX.sym("P", len(_P_NAMES))
        prm = dict(zip(_P_NAMES, ca.vertsplit(P), strict=True))
        mask = ca.SX.sym("mask", N + 1) if settling else None
        (p2, p1, p0), (a1, b1, a2, b2) = _coefficients(theta, tau)
        v, L = prm["v"], prm["L"]
        # u = −K x with K = (a, b, c) = (p0 L/v², p1 L/v, p2): the general law's row
        K = ca.vertcat(p0 * L / v**2, p1 * L / v, p2)
        # one RK4 step of length h = dt / 2^m of the closed loop, ẋ = h · f(x) on [0, 1]
        x = ca.SX.sym("x", nx)
        pk = ca.SX.sym("pk", 6)  # K (3), v, L, h
        u = -ca.dot(pk[:3], x[:3])
        if tau > 0:
            f = ca.vertcat(pk[3] * x[1], pk[3] / pk[4] * x[2], x[3], (u - x[3]) / tau)
        else:
            f = ca.vertcat(pk[3] * x[1], pk[3] / pk[4] * x[2], u)
        F = ca.integrator(
            "F", "rk", {"x": x, "p": pk, "ode": pk[5] * f}, 0.0, 1.0,
            {"number_of_finite_elements": 1, "simplify": True},
        )  # fmt: skip
        step = ca.Function("step", [pk], [ca.jacobian(F(x0=x, p=pk)["xf"], x)])
        Phi = step(ca.vertcat(K, v, L, prm["dt"] / 2**_SQUARINGS))
        for _ in range(_SQUARINGS):
            Phi = ca.mtimes(Phi, Phi)
        self.phi = ca.Function("Phi", [theta, P], [Phi])
        W = ca.SX.sym("W", nx, nx)
        X = ca.SX.sym("X", nx, N + 1)
        Pos, Neg = ca.SX.sym("Pos", N + 1), ca.SX.sym("Neg", N + 1)  # ε_G = Pos − Neg
        Xn = ca.mtimes(W, X[:, :N])
        eps = X[0, :].T + prm["ell"] * X[1, :].T
        uu = -(K[0] * X[0, :] + K[1] * X[1, :] + K[2] * X[2, :]).T
        x0 = ca.vertcat(prm["e0"] - prm["ell"] * prm["xi0"], prm["xi0"], ca.DM.zeros(nx - 2))
        g, lbg, ubg, names = [], [], [], []

        def add(expr, lo, hi, name):
            g.append(expr)
            n = expr.shape[0]
            lbg.extend([lo] * n if np.isscalar(lo) else lo)
            ubg.extend([hi] * n if np.isscalar(hi) else hi)
            names.extend([name] * n)

        add(ca.vec(W - Phi), 0.0, 0.0, "map")
        add(X[:, 0] - x0, 0.0, 0.0, "init")
        add(ca.vec(X[:, 1:] - Xn), 0.0, 0.0, "shooting")
        add(eps - Pos + Neg, 0.0, 0.0, "split")
        add(uu / prm["u_max"], -1.0, 1.0, "rate")
        pz = [P, mask] if settling else [P]
        if settling:
            slackb = prm["band"] + _BIG * (1 - mask)
            add((eps - slackb) / ca.fabs(prm["e0"]), -ca.inf, 0.0, "settling")
            add((eps + slackb) / ca.fabs(prm["e0"]), 0.0, ca.inf, "settling")
        scale = ca.vertcat(a1, a2) ** 2
        add(scale[0] - 4 * prm["zeta2"] * b1, 0.0, ca.inf, "damping")
        add(scale[1] - 4 * prm["zeta2"] * b2, 0.0, ca.inf, "damping")
        add(ca.log(p0) - prm["logp0cap"], -ca.inf, 0.0, "delay")
        if simple:  # K = (a, b + a L, b + v/L) of the simple law's two gains
            add(K[1] - (K[2] - v / L) - K[0] * L, 0.0, 0.0, "law")
        S = Pos + Neg  # = |ε_G| at the optimum
        J = ca.fabs(v) / ca.fabs(prm["e0"]) * prm["dt"] * (ca.sum1(S) - 0.5 * (S[0] + S[N]))
        if noise is not None:
            pn = ca.SX.sym("pn", nx * nx + nx + 4)
            std = _noise_std_expr(K, prm["ell"], pn, nx, noise == "gauss-markov")
            self.std = ca.Function("std", [theta, P, pn], [std])
            J = J + pn[-1] * std / ca.fabs(prm["e0"])
            pz.append(pn)
        z = ca.vertcat(theta, ca.vec(W), ca.vec(X), Pos, Neg)
        nlp = {"x": z, "p": ca.vertcat(*pz), "f": J, "g": ca.vertcat(*g)}
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-9,
            "ipopt.max_iter": 500,
            # J is O(1) against hundreds of inequality rows: from Ipopt's default μ0 = 0.1 the
            # barrier outweighs J and the iterates leave the response (100–500 iterations);
            # from 1e-3 a cold solve takes 20–30
            "ipopt.mu_init": 1e-3,
            # the bounds exactly (not relaxed by 1e-8): the rate bound at node 0 is the exact
            # peak a |e0| that the exact re-check tests, a relaxed one would fail it
            "ipopt.bound_relax_factor": 0.0,
            "show_eval_warnings": False,
        }
        self.solver = ca.nlpsol("nlp", "ipopt", nlp, opts)
        # the neighbour's optimum and re-solves after a small tightening start from the
        # previous primal-dual point with a small barrier parameter, so that they stay on the
        # same branch of the problem; the adaptive barrier update then takes a few iterations
        # where the monotone one needs tens to hundreds from a point off the central path
        warm = dict(opts)
        warm.update({
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": 1e-6,
            "ipopt.mu_strategy": "adaptive",
            "ipopt.warm_start_bound_push": 1e-9,
            "ipopt.warm_start_mult_bound_push": 1e-9,
            "ipopt.warm_start_slack_bound_push": 1e-9,
        })  # fmt: skip
        self.warm_solver = ca.nlpsol("nlp_warm", "ipopt", nlp, warm)
        nz = z.shape[0]
        self.lbx, self.ubx = np.full(nz, -np.inf), np.full(nz, np.inf)
        self.lbx[:3], self.ubx[:3] = -25.0, 25.0
        # the bounds that are parameters (set per solve in _bounds): the steering angle
        # X[2, k], and the overshoot on Neg (e0 > 0) or Pos (e0 < 0)
        x_at = 3 + nx * nx
        self.i_steer = x_at + 2 + nx * np.arange(N + 1)
        self.i_pos = x_at + nx * (N + 1) + np.arange(N + 1)
        self.i_neg = self.i_pos + N + 1
        self.lbx[self.i_pos], self.lbx[self.i_neg] = 0.0, 0.0
        self.lbg, self.ubg, self.names = np.array(lbg), np.array(ubg), np.array(names)
        self.nx, self.settling, self.noise, self.simple = nx, settling, noise, simple

    def solve(self, params, theta0, mask=None, z0=None):
        pall = self._pall(params, mask)
        # initial states: the previous solution, or the response of the warm start
        duals = {}
        solver = self.solver
        if isinstance(z0, tuple):  # (z, lam_x, lam_g) of the previous solve
            z0, duals["lam_x0"], duals["lam_g0"] = z0
            solver = self.warm_solver
        elif z0 is None:
            z0 = self._initial(params, theta0)
        z0 = np.array(z0, dtype=float)
        z0[:3] = np.clip(z0[:3], -24.0, 24.0)
        lbx, ubx, i_os = self._bounds(params)
        r = solver(x0=z0, p=pall, lbg=self.lbg, ubg=self.ubg, lbx=lbx, ubx=ubx, **duals)
        stats = solver.stats()
        z = np.asarray(r["x"]).ravel()
        gval = np.asarray(r["g"]).ravel()
        lam = np.asarray(r["lam_g"]).ravel()
        lam_x = np.asarray(r["lam_x"]).ravel()
        ok = stats["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        active = set()
        tol_a = 1e-6 * max(1.0, float(np.max(np.abs(lam)))) if lam.size else 0.0
        for name in ("rate", "settling", "damping", "delay"):
            sel = self.names == name
            if sel.any() and np.any(np.abs(lam[sel]) > tol_a):
                active.add(name)
        # the bound multipliers, in the units of the rows' (X[2] / g_max, ε_G / |e0|)
        if np.any(np.abs(lam_x[self.i_steer]) * params["g_max"] > tol_a):
            active.add("steer")
        # the overshoot is the UPPER bound of its part (> 0 multiplier); the lower bound 0 of
        # that part holds wherever ε_G has the other sign and says nothing about the overshoot
        if np.any(lam_x[i_os] * abs(params["e0"]) > tol_a):
            active.add("overshoot")
        return {
            "ok": ok,
            "status": stats["return_status"],
            "theta": z[:3],
            "cost": float(r["f"]),
            "active": active,
            "g": gval,
            "z": z,
            "warm": (z, np.asarray(r["lam_x"]).ravel(), lam),
        }

    def _bounds(self, params):
        """lbx, ubx of a solve, and the indices of the overshoot bound."""
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        lbx[self.i_steer], ubx[self.i_steer] = -params["g_max"], params["g_max"]
        i_os = self.i_neg if params["e0"] > 0 else self.i_pos
        ubx[i_os] = params["os_max"] * abs(params["e0"])  # −sgn(e0) ε_G ≤ os_max |e0|
        return lbx, ubx, i_os

    def _initial(self, params, theta0):
        """The NLP variables of θ0's response: W = Φ(θ0) and X_k+1 = W X_k (feasible start)."""
        N, nx = self.N, self.nx
        Phi = np.asarray(self.phi(theta0, self._pvec(params)))
        X = np.zeros((nx, N + 1))
        X[:, 0] = [params["e0"] - params["ell"] * params["xi0"], params["xi0"], *([0.0] * (nx - 2))]
        for k in range(N):
            X[:, k + 1] = Phi @ X[:, k]
        eps = X[0] + params["ell"] * X[1]
        W = Phi.ravel(order="F")
        pos, neg = np.maximum(eps, 0.0), np.maximum(-eps, 0.0)
        return np.concatenate([np.asarray(theta0, float), W, X.T.ravel(), pos, neg])

    @staticmethod
    def _pvec(params):
        return np.array([params[k] for k in _P_NAMES], dtype=float)

    def _pall(self, params, mask):
        parts = [self._pvec(params)]
        if self.settling:
            parts.append(mask)
        if self.noise is not None:
            parts.append(params["noise"])
        return np.concatenate(parts)


def _noise_std_expr(K, ell, pn, nx, markov):
    """std(ε_G) under pose noise as a CasADi expression of the law's row K (see noise_std).

    ``pn`` = (vec Φ (column-major), Γ, σ_ε, σ_ξ, φ, w): the ZOH map of the open loop at T (it
    does not depend on the gains), the noise and the weight. The sampled loop
    x[k+1] = (Φ − Γ K) x[k] − Γ (k_ε n_ε + k_ξ n_ξ), with k_ε = K0, k_ξ = K1 − ℓ K0, is augmented
    by the Gauss–Markov states n[k+1] = φ n[k] + √(1 − φ²) σ w[k] when ``markov``; its
    steady-state covariance P = F P Fᵀ + G Gᵀ is the linear system (I − F ⊗ F) vec P = vec GGᵀ
    restricted to the lower triangle of the symmetric P, solved in the graph (``ca.solve``).
    """
    Phi = ca.reshape(pn[: nx * nx], nx, nx)
    Gam = pn[nx * nx : nx * nx + nx]
    sig_e, sig_x, phi = pn[nx * nx + nx], pn[nx * nx + nx + 1], pn[nx * nx + nx + 2]
    Kfull = ca.vertcat(K, ca.DM.zeros(nx - 3))
    Acl = Phi - ca.mtimes(Gam, Kfull.T)
    Bn = -ca.horzcat(Gam * K[0], Gam * (K[1] - ell * K[0]))
    if markov:
        F = ca.vertcat(ca.horzcat(Acl, Bn), ca.horzcat(ca.DM.zeros(2, nx), phi * ca.DM.eye(2)))
        r = ca.sqrt(1.0 - phi**2)
        G = ca.vertcat(ca.DM.zeros(nx, 2), ca.diag(ca.vertcat(r * sig_e, r * sig_x)))
    else:
        F, G = Acl, ca.horzcat(Bn[:, 0] * sig_e, Bn[:, 1] * sig_x)
    m = F.shape[0]
    low = [(i, j) for j in range(m) for i in range(j, m)]
    D = np.zeros((m * m, len(low)))  # vec P = D vech P
    for k, (i, j) in enumerate(low):
        D[i + j * m, k] = D[j + i * m, k] = 1.0
    E = np.zeros((len(low), m * m))  # vech P = E vec P
    for k, (i, j) in enumerate(low):
        E[k, i + j * m] = 1.0
    M = ca.mtimes([ca.DM(E), ca.DM.eye(m * m) - ca.kron(F, F), ca.DM(D)])
    q = ca.mtimes(ca.DM(E), ca.vec(ca.mtimes(G, G.T)))
    Q, R = ca.qr(M)
    x = ca.solve(R, ca.mtimes(Q.T, q))
    for _ in range(_REFINE):  # the symbolic QR is not pivoted: iterative refinement
        x = x + ca.solve(R, ca.mtimes(Q.T, q - ca.mtimes(M, x)))
    Pv = ca.mtimes(ca.DM(D), x)
    P = ca.reshape(Pv, m, m)
    ce = ca.vertcat(1.0, ell, ca.DM.zeros(m - 2))
    return ca.sqrt(ca.mtimes([ce.T, P, ce]))


def _noise_params(robot, v, noise, weight):
    """The ``pn`` parameters of :func:`_noise_std_expr`: ZOH map of the open loop at T."""
    A, B = _open_matrices(np.array([v]), float(robot.wheelbase), float(robot.steer_lag))
    T = float(robot.control_period)
    Phi, Gam = _zoh_batch(A, B[None], T)
    tc = float(noise.correlation_time)
    phi = math.exp(-T / tc) if tc > 0 else 0.0
    return np.concatenate(
        [Phi[0].ravel(order="F"), Gam[0, :, 0], [noise.sigma_eps, noise.sigma_xi, phi, weight]]
    )


# ---------------------------------------------------------------------------------------------
# exact evaluation as check sees it
# ---------------------------------------------------------------------------------------------
def _gains(theta, tau, v, L, simple=False):
    (p2, p1, p0), _ = _coefficients(np.asarray(theta, dtype=float), tau)
    return (*_gains_of(np.array([p2, p1, p0]), v, L, simple), (p2, p1, p0))


def _gains_of(p, v, L, simple):
    """(a, b, c) of the nominal cubic's coefficients p = (p2, p1, p0) (..., 3); c None for the
    simple law, whose row K = (a, b + a L, b + v/L) gives a = p0 L/v², b = p2 − v/L."""
    if simple:
        return p[..., 2] * L / v**2, p[..., 0] - v / L, None
    return p[..., 2] * L / v**2, p[..., 1] * L / v, p[..., 0]


def _evaluate(variant, spec, robot, v, a, b, c):
    """The constrained quantities of one entry as ``check`` evaluates them."""
    L, tau, T = float(robot.wheelbase), float(robot.steer_lag), float(robot.control_period)
    pred = predict(
        variant, a, b, c, v, L, steer_lag=tau, initial_offset=spec.initial_offset,
        initial_heading=spec.initial_heading, noise=spec.noise, period=T,
    )  # fmt: skip
    model = LoopModel(variant, L, tau, T, "time", L)
    tol = spec.wheelbase_tolerance
    lps = L * np.linspace(1 - tol, 1 + tol, 9)
    met = model.metrics(a, b, c, v, lps, which={"poles", "discrete"})
    nominal = model.metrics(a, b, c, v)
    zeta = float(min(np.min(met["zeta"]), np.min(met["zeta_d"]), nominal["zeta"]))
    return {
        "rate": float(pred["peak_rate_cmd"][0]) / (spec.rate_headroom * robot.steer_rate_max),
        "steer": float(pred["peak_steer"][0]) / robot.steer_max,
        "overshoot": float(pred["overshoot"][0]),
        "settling": float(pred["settling_distance"][0]),
        "zeta": zeta,
        "zeta_nominal": float(nominal["zeta"]),
        "delay": float(nominal["delay_margin_pose"]),
        "stable": bool(nominal["stable"]),
        "error_distance": float(pred["error_distance"][0]),
        "cost": _cost(spec, float(pred["error_distance"][0]), float(pred["std_eps"][0])),
        "pred": {k: float(x[0]) for k, x in pred.items()},
    }


def _cost(spec, J, std_eps):
    """The objective J + w · std(ε_G) / |e0| [m] (J alone when w = 0)."""
    if spec.noise_weight == 0:
        return J
    return J + spec.noise_weight * std_eps / abs(spec.initial_offset)


def _violations(spec, ev):
    out = {}
    if ev["rate"] > 1.0 + 1e-9:
        out["rate"] = ev["rate"]
    if ev["steer"] > 1.0 + 1e-9:
        out["steer"] = ev["steer"]
    if spec.max_overshoot is not None and ev["overshoot"] > spec.max_overshoot + 1e-9:
        out["overshoot"] = ev["overshoot"]
    if (
        spec.max_settling_distance is not None
        and ev["settling"] > spec.max_settling_distance + 1e-9
    ):
        out["settling"] = ev["settling"]
    if ev["zeta"] < spec.min_damping:
        out["damping"] = ev["zeta"]
    if ev["delay"] < spec.delay:
        out["delay"] = ev["delay"]
    return out


_PROBLEMS = {}


def _problem(tau, nodes, settling, noise=None, simple=False):
    """The cached NLP of (τ, nodes, settling, noise term: None, "white" or "gauss-markov",
    simple law)."""
    key = (float(tau), int(nodes), bool(settling), noise, bool(simple))
    if key not in _PROBLEMS:
        _PROBLEMS[key] = _Problem(tau, nodes, settling, noise, simple)
    return _PROBLEMS[key]


def _cold_start(prob, params, theta, mask, z_warm):
    """The start of a solve: ``z_warm``; for a cold solve of a noise-weighted problem, the
    primal optimum of J alone from θ (far from it the sampled loop's Lyapunov solution is
    steep, and Ipopt wanders there), else None (the response of θ)."""
    if z_warm is not None or prob.noise is None:
        return z_warm
    pre = _problem(prob.tau, prob.N, prob.settling, None, prob.simple)
    pre = pre.solve(params, theta, mask, None)
    return pre["z"] if pre["ok"] else None


def _noise_kind(spec):
    """The noise term of the spec's NLP: None (w = 0), "white" or "gauss-markov"."""
    if spec.noise_weight == 0:
        return None
    return "gauss-markov" if spec.noise.correlation_time > 0 else "white"


def _grid_candidates(v, spec, robot, simple=False):
    """Cubic coefficients (p2, p1, p0) of a coarse grid of designs (m, 3), and each one's ζ.

    At t = 0 the law commands |u| = a |e0| = p0 L |e0| / v², so the rate limit bounds
    p0 = λ ω_n² ≤ p0_max = u_max v² / (L |e0|): the grid spreads a fraction r of p0_max over
    the real pole λ = k ω_n and the pair (ζ, ω_n). Simple law: the factor s² + b s + a v with
    (ζ, ω_n), ζ > 1 two reals, times (s + v/L); a ≤ u_max / |e0| bounds ω_n² = a v.
    """
    L = float(robot.wheelbase)
    u_max = spec.rate_headroom * robot.steer_rate_max
    if simple:
        out, zs = [], []
        for r in np.geomspace(0.05, 0.97, 12):
            w = math.sqrt(r * u_max * v / abs(spec.initial_offset))
            for z in (0.5, 0.6, 0.7, 0.8, 0.9, 0.999, 1.2, 1.6, 2.4):
                out.append(np.polymul([1.0, 2 * z * w, w * w], [1.0, v / L])[1:])
                zs.append(z)
        return np.array(out), np.array(zs)
    p0_max = u_max * v * v / (L * abs(spec.initial_offset))
    r, k, z = (
        x.ravel()
        for x in np.meshgrid(
            [0.3, 0.6, 0.85, 0.97], np.geomspace(0.05, 5.0, 9), [0.5, 0.6, 0.7, 0.8, 0.9, 0.999],
            indexing="ij",
        )
    )  # fmt: skip
    w = (r * p0_max / k) ** (1.0 / 3.0)
    # (s + k ω)(s² + 2 ζ ω s + ω²)
    return np.stack([k * w + 2 * z * w, w * w + 2 * z * k * w * w, k * w**3], axis=-1), z


def _grid_start(variant, spec, robot, v):
    """The coarse grid's best J and the starts θ of its branches (best first).

    The grid designs are screened with margins (rate and angle 2 %, overshoot 10 %, damping
    0.05 nominal), so that its best J is that of a design that meets the constraints.

    Returns
    -------
    best : float
        The best cost (J, plus the noise term when weighted) of a screened grid design [m]
        (inf: none).
    starts : list of ndarray
        θ of the best design of the oscillatory (pair ζ ≤ 0.7, or ≤ ζ_min + 0.05 when that is
        higher) and of the well-damped (ζ ≥ 0.05 above that) branch, the better one first (the
        first candidate when none passes the screen).
    """
    L, tau = float(robot.wheelbase), float(robot.steer_lag)
    simple = law_of(variant) == "simple"
    p, zeta_pair = _grid_candidates(v, spec, robot, simple)
    a, b, c = _gains_of(p, v, L, simple)
    pred = predict(
        variant, a, b, c, np.full(a.shape, v), L, steer_lag=tau,
        initial_offset=spec.initial_offset, initial_heading=spec.initial_heading,
        period=float(robot.control_period), steps=1000,
        noise=spec.noise if spec.noise_weight > 0 else None,
    )  # fmt: skip
    model = LoopModel(variant, L, tau, None, "time", L)
    zeta = model.metrics(a, b, c, np.full(a.shape, v), which={"poles"})["zeta"]
    ok = (
        (pred["peak_rate_cmd"] <= 0.98 * spec.rate_headroom * robot.steer_rate_max)
        & (pred["peak_steer"] <= 0.98 * robot.steer_max)
        & (zeta >= spec.min_damping + 0.05)
    )
    if spec.max_overshoot is not None:
        ok &= pred["overshoot"] <= 0.9 * spec.max_overshoot
    if spec.max_settling_distance is not None:
        ok &= pred["settling_distance"] <= spec.max_settling_distance
    J = np.where(ok, _cost(spec, pred["error_distance"], pred["std_eps"]), np.inf)
    split = max(0.7, spec.min_damping + 0.05)  # the screen passes pairs of ζ ≥ ζ_min + 0.05
    branches = (zeta_pair <= split + 1e-9, zeta_pair >= split + 0.05)
    best = [int(np.argmin(np.where(sel, J, np.inf))) for sel in branches]
    best = sorted((i for i in best if np.isfinite(J[i])), key=lambda i: J[i]) or [0]
    # the simple law's start is its gains exactly (then the NLP's law constraint holds)
    quartics = [p[i] if simple else _with_servo(p[i], tau) for i in best]
    return float(np.min(J)), [_theta_of(q, tau) for q in quartics]


def _with_servo(p, tau):
    """Quartic coefficients τ(s⁴ …)[2:] of a cubic's poles with the servo pole −1/τ."""
    if tau <= 0:
        return p
    return tau * np.real(np.poly([*np.roots([1.0, *p]), -1.0 / tau]))[2:]


def _initial_theta(tau, v, spec, robot, variant="12"):
    """The start of an entry: the best design of a coarse grid (:func:`_grid_start`)."""
    return _grid_start(variant, spec, robot, v)[1][0]


def _solve_entry(variant, spec, robot, v, theta0, duals=None, reach=None):
    """Optimise one entry, tightening until the exact evaluation meets every constraint.

    ``duals`` (the neighbour's multipliers ``(lam_x, lam_g)``) warm-starts the first solve
    from θ0's response with those multipliers and a small barrier parameter (a cold
    solve if that fails); a re-solve on a new horizon is warm-started the same way. ``reach``
    (a settling distance [m]: the neighbour's, or that of the best optimum at this speed so far)
    sets the first horizon to 4 reach / |v| (else: 4 settling times of θ0's response).
    """
    L, tau = float(robot.wheelbase), float(robot.steer_lag)
    ell = L if guide_point_of(variant) == "C" else 0.0
    settling = spec.max_settling_distance is not None
    kind = _noise_kind(spec)
    simple = law_of(variant) == "simple"
    prob = _problem(tau, spec.nodes, settling, kind, simple)
    # horizon from the warm start's slowest closed-loop pole, extended when the tail matters
    horizon = None if reach is None else _horizon(reach, v, tau)
    tight = {"rate": 1.0, "steer": 1.0, "overshoot": 1.0, "settling": 1.0}
    zeta_t = spec.min_damping
    logcap = 1e3
    theta = np.asarray(theta0, dtype=float)
    solves = 0
    retimed = 0
    z_warm = None
    last = None
    best_ok = None
    for _ in range(12):
        a, b, c, p = _gains(theta, tau, v, L, simple)
        if horizon is None:  # about 4 settling times of the start (see the retiming below)
            horizon = _horizon(_evaluate(variant, spec, robot, v, a, b, c)["settling"], v, tau)
            if not math.isfinite(horizon):
                eig = np.roots([tau, 1.0, *p]) if tau > 0 else np.roots([1.0, *p])
                horizon = min(12.0 / float(np.min(-eig.real)), 400.0 / max(abs(v), 1e-3))
        params = {
            "v": v, "L": L, "ell": ell, "e0": spec.initial_offset, "xi0": spec.initial_heading,
            "dt": horizon / prob.N,
            "u_max": spec.rate_headroom * robot.steer_rate_max * tight["rate"],
            "g_max": robot.steer_max * tight["steer"],
            "os_max": _BIG if spec.max_overshoot is None
            else spec.max_overshoot * tight["overshoot"] * (1 - spec.schedule_margin),
            "band": _BAND * abs(spec.initial_offset) * tight["settling"],
            "zeta2": max(zeta_t, 0.0) ** 2, "logp0cap": logcap,
        }  # fmt: skip
        if kind is not None:
            params["noise"] = _noise_params(robot, v, spec.noise, spec.noise_weight)
        mask = None
        if settling:
            t = np.arange(prob.N + 1) * params["dt"]
            reach = spec.max_settling_distance * (1 - spec.schedule_margin)
            mask = (t * abs(v) >= reach).astype(float)
        if duals is not None and z_warm is None:
            z_warm = (prob._initial(params, theta), *duals)
        res = prob.solve(params, theta, mask, _cold_start(prob, params, theta, mask, z_warm))
        solves += 1
        if not res["ok"] and duals is not None:  # the borrowed multipliers misled it: cold
            res = prob.solve(params, theta, mask, _cold_start(prob, params, theta, mask, None))
            solves += 1
        duals = None
        if not res["ok"]:
            return best_ok, res, solves
        theta, z_warm = res["theta"], res["warm"]
        a, b, c, p = _gains(theta, tau, v, L, simple)
        if math.log(p[2]) >= logcap - 1e-6:  # the delay cap (set from the exact margin) binds
            res["active"].add("delay")
        ev = _evaluate(variant, spec, robot, v, a, b, c)
        if kind is not None:  # the std of the NLP's own expression, at the solution
            ev["noise_std_nlp"] = float(prob.std(theta, prob._pvec(params), params["noise"]))
        last = (res, ev, a, b, c, p)
        bad = _violations(spec, ev)
        # horizon: about 4 settling times of the solution (long enough for the tail of J,
        # short enough for the nodes to resolve the response); re-solve when it moves much
        want = _horizon(ev["settling"], v, tau)
        if not 0.7 * want <= horizon <= 1.5 * want and retimed < 4:
            # the new interval length: this optimum's response on it, its multipliers
            horizon, retimed, z_warm, duals = want, retimed + 1, None, res["warm"][1:]
            continue
        if not bad:
            return last, res, solves
        if "damping" in bad:
            zeta_t += spec.min_damping - bad["damping"] + 2e-4
        if "delay" in bad:  # the margin goes about as p0^(-1/2); 1e-3 beyond, not asymptotic
            logcap = math.log(p[2]) + 2.0 * math.log(max(bad["delay"] / spec.delay, 0.5)) - 1e-3
        for key in ("rate", "steer"):
            if key in bad:
                tight[key] *= (1 - 1e-5) / bad[key]
        if "overshoot" in bad and spec.max_overshoot:
            tight["overshoot"] *= (1 - 1e-4) * spec.max_overshoot / bad["overshoot"]
        if "settling" in bad:
            tight["settling"] *= 0.8
    res = last[0] if last else res
    return best_ok, res, solves


def optimize_entries(variant, spec, robot, speeds, known=None):
    """Optimise every speed (warm start from the neighbour); see the module docstring.

    The problem is not convex (the overshoot bound splits it into an oscillatory and an
    overdamped branch). An entry is solved from the (at most two) distinct optima of its
    neighbour within 10 % of its best (with their multipliers: a primal-dual warm start of a
    few Ipopt iterations, so that each branch is followed along the speeds; see
    :func:`_distinct`) and from the best design of a coarse grid (:func:`_grid_start`; a branch
    can appear between two speeds), on the horizon of the best optimum found so far; from the
    grid's other branch too when the entry has no neighbour's optimum to follow or no optimum
    beats the grid's best feasible design.

    Parameters
    ----------
    known : dict, optional
        speed → EntryResult already optimised (not solved again).

    Returns
    -------
    list of EntryResult
        In the order of ``speeds`` (sorted by |v| internally for the warm starts).

    Raises
    ------
    Infeasible
        With the constraint that cannot be met and the best reachable value.
    """
    tau = float(robot.steer_lag)
    known_in = dict(known or {})
    known = dict(known_in)
    order = np.argsort(np.abs(np.asarray(speeds, dtype=float)))[::-1]  # fast first
    out = {}
    chains, prev = [], None  # (θ, multipliers, reach) of the previous speed's best optima
    for i in order:
        v = float(speeds[i])
        if v in known:
            out[i] = known[v]
            continue
        near = [k for k in known if k * v > 0]
        if near and (prev is None or prev not in near):
            nearest = known[min(near, key=lambda k: abs(k - v))]
            chains = [
                (
                    _theta_of(_coefficients_of(nearest, robot, variant), tau),
                    None,
                    nearest.metrics["settling"],
                )
            ]
        found, solves, links = None, 0, []

        def keep(got, n, links=links):
            nonlocal found, solves
            solves += n
            if got is not None:
                ev = got[1]
                links.append((ev["cost"], got[0]["theta"], got[0]["warm"][1:], ev["settling"]))
                if found is None or got[1]["cost"] < found[1]["cost"]:
                    found = got

        for theta, duals, reach in chains:
            keep(*_solve_entry(variant, spec, robot, v, theta, duals, reach)[::2])
        # the chains follow their branches; a branch can appear as the speed changes, so the
        # grid's best design is always a start too, and every grid branch when there is no
        # branch to follow or still behind (on the horizon of the best optimum so far: where it
        # leads there, no re-timing)
        grid_j, grid_starts = _grid_start(variant, spec, robot, v)
        for k, start in enumerate(grid_starts):
            if k == 0 or not chains or found is None or found[1]["cost"] > grid_j:
                reach = None if found is None else found[1]["settling"]
                keep(*_solve_entry(variant, spec, robot, v, start, None, reach)[::2])
        if found is None:
            raise _diagnose(variant, spec, robot, v)
        res, ev, a, b, c, _ = found
        chains, prev = _distinct(links, tau), v
        poles = poles_of_gains(variant, a, b, c, v, float(robot.wheelbase))
        active = set(res["active"])
        if spec.max_settling_distance is not None and (
            ev["settling"] > 0.85 * spec.max_settling_distance
        ):
            active.add("settling")  # the band constraint shapes the tail
        for key, lim in (("rate", 1.0), ("steer", 1.0)):
            if ev[key] > 0.995 * lim:
                active.add(key)
        if spec.max_overshoot is not None and ev["overshoot"] > 0.97 * spec.max_overshoot:
            active.add("overshoot")
        if ev["zeta"] < spec.min_damping + 0.01:
            active.add("damping")
        out[i] = EntryResult(
            speed=v, a=float(a), b=float(b), c=math.nan if c is None else float(c), poles=poles,
            zeta=float(ev["zeta"]), cost=float(ev["cost"]),
            active=tuple(sorted(active)), metrics=ev, solves=solves,
        )  # fmt: skip
        known[v] = out[i]
    # a second pass over the entries whose J is a bump between its neighbours (a local
    # optimum on the other branch): re-solve from each neighbour's optimum, on the horizon of
    # the start's own response at this speed and on that of the neighbour's settling distance
    # (which of the two reaches the better branch varies from entry to entry), keep the best
    srt = sorted(range(len(speeds)), key=lambda k: float(speeds[k]))
    for pos in range(1, len(srt) - 1):
        i, lo, hi = srt[pos], srt[pos - 1], srt[pos + 1]
        if out[i].cost <= max(out[lo].cost, out[hi].cost) or out[i].speed in (known_in or {}):
            continue
        v = out[i].speed
        for j in (lo, hi):
            start = _theta_of(_coefficients_of(out[j], robot, variant), tau)
            for reach in (None, out[j].metrics["settling"]):
                got, _, n = _solve_entry(variant, spec, robot, v, start, None, reach)
                if got is not None and got[1]["cost"] < out[i].cost:
                    out[i] = _entry_result(spec, robot, variant, v, got, out[i].solves + n)
    return [out[i] for i in range(len(speeds))]


def _horizon(settling, v, tau):
    """About 4 settling times [s]: long enough for the tail of J, short enough for the nodes."""
    t_settle = max(settling / abs(v), 1e-3)
    return min(max(4.0 * t_settle, 8.0 * tau, 1.0), 400.0 / max(abs(v), 1e-3))


def _distinct(links, tau):
    """The chains of the next speed: the two best distinct optima, (θ, λ, reach).

    Two optima are one when their θ, taken with the factor of the smaller α first (θ and
    (−θ0, θ2, θ1) are the same quartic when τ > 0), differ by less than 0.2 (20 % in the
    factors' coefficients): the same optimum solved on two horizons differs by a few 0.01. A
    branch more than 10 % behind the best is not followed (the grid's starts search every speed
    afresh).
    """

    def canonical(theta):
        return np.array([-theta[0], theta[2], theta[1]]) if tau > 0 and theta[0] > 0 else theta

    out, best = [], min((x[0] for x in links), default=None)
    for link in sorted(links, key=lambda x: x[0]):
        t = canonical(link[1])
        if (
            len(out) < 2
            and link[0] <= 1.1 * best
            and all(np.max(np.abs(t - canonical(o[0]))) > 0.2 for o in out)
        ):
            out.append(link[1:])
    return out


def _entry_result(spec, robot, variant, v, found, solves):
    res, ev, a, b, c, _ = found
    poles = poles_of_gains(variant, a, b, c, v, float(robot.wheelbase))
    active = set(res["active"])
    for key in ("rate", "steer"):
        if ev[key] > 0.995:
            active.add(key)
    if spec.max_overshoot is not None and ev["overshoot"] > 0.97 * spec.max_overshoot:
        active.add("overshoot")
    if spec.max_settling_distance is not None and (
        ev["settling"] > 0.85 * spec.max_settling_distance
    ):
        active.add("settling")
    if ev["zeta"] < spec.min_damping + 0.01:
        active.add("damping")
    return EntryResult(
        speed=v, a=float(a), b=float(b), c=math.nan if c is None else float(c), poles=poles,
        zeta=float(ev["zeta"]), cost=float(ev["cost"]),
        active=tuple(sorted(active)), metrics=ev, solves=solves,
    )  # fmt: skip


def _coefficients_of(entry, robot, variant):
    """(p2, p1, p0) of an optimised entry's gains (the nominal cubic of the law's row)."""
    L, v = float(robot.wheelbase), entry.speed
    c = None if law_of(variant) == "simple" else entry.c
    k = feedback_row(variant, entry.a, entry.b, c, v, L)
    return np.array([k[2], k[1] * v / L, k[0] * v * v / L])


def _diagnose(variant, spec, robot, v):
    """Which constraint makes the entry infeasible, and the best value reachable for it."""

    def feasible(s):
        found, _, _ = _solve_entry(
            variant, s, robot, v, _initial_theta(robot.steer_lag, v, s, robot, variant)
        )
        return found

    if spec.max_settling_distance is not None:
        relaxed = dataclasses.replace(spec, max_settling_distance=None)
        found = feasible(relaxed)
        if found is not None:
            hi = max(found[1]["settling"], spec.max_settling_distance)
            lo = spec.max_settling_distance
            for _ in range(10):
                mid = 0.5 * (lo + hi)
                if feasible(dataclasses.replace(spec, max_settling_distance=mid)) is not None:
                    hi = mid
                else:
                    lo = mid
                if hi - lo < 0.01 * hi:
                    break
            return Infeasible(
                f"--max-settling-distance: at v = {v:g} m/s the truck cannot settle within "
                f"{spec.max_settling_distance:g} m under the other constraints (steering rate "
                f"{spec.rate_headroom:g} × {math.degrees(robot.steer_rate_max):g} deg/s); the "
                f"shortest settling distance it can reach is about {hi:.3g} m",
                "settling", hi, v,
            )  # fmt: skip
        spec = relaxed
    if spec.max_overshoot is not None:
        relaxed = dataclasses.replace(spec, max_overshoot=None)
        found = feasible(relaxed)
        if found is not None:
            lo, hi = spec.max_overshoot, max(found[1]["overshoot"], spec.max_overshoot)
            for _ in range(10):
                mid = 0.5 * (lo + hi)
                if feasible(dataclasses.replace(spec, max_overshoot=mid)) is not None:
                    hi = mid
                else:
                    lo = mid
            return Infeasible(
                f"--max-overshoot: at v = {v:g} m/s an overshoot of {spec.max_overshoot:g} "
                f"cannot be met under the other constraints; the smallest reachable is about "
                f"{hi:.3g}",
                "overshoot", hi, v,
            )  # fmt: skip
    return Infeasible(
        f"at v = {v:g} m/s no gains meet the steering-rate, steering-angle, damping "
        f"(>= {spec.min_damping:g}) and delay (>= {spec.delay:g} s) constraints together",
        "damping", None, v,
    )  # fmt: skip


def optimize_table(mode, law, variant, spec, speeds, robot, *, source=None, known=None):
    """A gain table of optimised entries (time domain), with the spec in ``design.optimize``.

    Returns
    -------
    table : GainTable
    results : list of EntryResult
    """
    law, variant = _resolve_variant(mode, law, variant, source)
    v = np.sort(np.asarray(speeds, dtype=float).reshape(-1))
    if v.size == 0 or np.any(v == 0) or np.any(np.diff(v) == 0):
        raise input_error(source, "speeds", list(v), "distinct speeds ≠ 0 with --optimize")
    if mode == "cruise" and np.any(v < 0):
        raise input_error(source, "speeds", float(v.min()), "speeds v > 0 in cruise mode")
    results = optimize_entries(variant, spec, robot, v, known)
    return _table(mode, law, variant, spec, robot, results), results


def _table(mode, law, variant, spec, robot, results):
    L = float(robot.wheelbase)
    v = np.array([r.speed for r in results])
    a = np.array([r.a for r in results])
    b = np.array([r.b for r in results])
    c = None if law == "simple" else np.array([r.c for r in results])
    guide = guide_point_of(variant)
    return GainTable(
        mode=mode,
        law=law,
        variant=variant,
        guide_point=guide,
        guide_offset=L if guide == "C" else 0.0,
        wheelbase=L,
        pole_domain="time",
        design={"unit": POLE_UNITS["time"], "optimize": spec.record(robot)},
        speeds=v,
        a=a,
        b=b,
        c=c,
        poles=poles_of_gains(variant, a, b, c, v, L),
    )
