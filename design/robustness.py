"""The guidance loop of a gain table under uncertainty: mismatch, servo lag, schedule envelope.

Owns the numeric loop model used by ``tricycle check`` (SPEC §4.4):

- :func:`coefficient_function`: the closed-loop characteristic coefficients with the plant's
  wheelbase L′ distinct from the controller's L, lambdified from the symbolic derivation
  :func:`design.derivation.derive` ``(variant, mismatch=True)`` (nothing typed in by hand);
- :class:`LoopModel`: that loop plus the steering-servo lag τ and the control period T, with
  every criterion of :mod:`design.margins` evaluated at once over arrays of gains and speeds;
- :func:`fixed_gain_interval` (one entry) and :func:`fixed_gain_intervals` (many): THE stable
  speed interval of FIXED gains, exact (the Hurwitz conditions are polynomials in v; their real
  roots are the Routh boundaries); with τ = 0 and L′ = L it is the ideal loop's interval of
  Routh–Hurwitz (18)/(19), e.g. 0 < v < b c / a for the general law;
- :func:`envelope_pieces` and :func:`schedule_unstable_ranges`: the speed envelope of a table
  (its range per direction widened by the speed tolerance, plus the held region toward zero)
  split where the schedule changes form, and the exact unstable speed ranges of the scheduled
  gains on it (on each piece the gains are linear in v, so the Hurwitz conditions are
  polynomials in v again);
- :func:`minimise_on_pieces` and :func:`minimise_on_interval`: a fine sweep plus
  golden-section refinement, for the criteria without a closed form (damping, decay, discrete
  eigenvalues, delay margin) along the schedule and over the wheelbase-tolerance interval.
"""

import itertools
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from tricycle_workbench.design import margins as mg
from tricycle_workbench.design.derivation import derive

__all__ = [
    "LoopModel",
    "coefficient_function",
    "envelope_pieces",
    "fixed_gain_interval",
    "fixed_gain_intervals",
    "merge_ranges",
    "minimise_on_interval",
    "minimise_on_pieces",
    "piece_polynomials",
    "refine_on_pieces",
    "schedule_unstable_ranges",
    "sweep_grid",
]

_GOLD = (np.sqrt(5.0) - 1.0) / 2.0
_NODES = np.array([0.1, 0.3, 0.5, 0.7, 0.9])  # interior fit nodes: exact for degree <= 4
_VANDER_INV = np.linalg.inv(np.vander(_NODES, 5))
_U_NODES = np.array([-1.6, -0.8, 0.0, 0.8, 1.6])  # fixed gains: u = v / |v_entry|, 0 at v = 0
_U_VANDER_INV = np.linalg.inv(np.vander(_U_NODES, 5))


@cache
def coefficient_function(variant):
    """Closed-loop coefficients (1, p2, p1, p0) with wheelbase mismatch, from the derivation.

    Parameters
    ----------
    variant : str
        Law variant ``"11"`` … ``"22"``.

    Returns
    -------
    callable
        ``f(a, b, c, v, wheelbase, wheelbase_plant) -> ndarray (..., 4)``, vectorised; ``c``
        is ignored by the simple law (pass 0 or NaN). ``wheelbase`` is the controller's L
        (its gains, ε_C, ξ_r and (v/L) γ), ``wheelbase_plant`` the vehicle's L′.
    """
    model = derive(variant, mismatch=True)
    S = model.symbols
    args = (S["a"], S["b"], S["c"], S["v"], S["L"], S["Lp"])
    funcs = [sp.lambdify(args, cf, "numpy") for cf in model.coefficients]
    simple = model.law == "simple"

    def evaluate(a, b, c, v, wheelbase, wheelbase_plant):
        if c is None or simple:
            c = 0.0
        vals = [np.asarray(x, dtype=float) for x in (a, b, c, v, wheelbase, wheelbase_plant)]
        shape = np.broadcast_shapes(*(x.shape for x in vals))
        out = np.empty((*shape, 4))
        for i, f in enumerate(funcs):
            out[..., i] = np.broadcast_to(f(*vals), shape)
        return out

    return evaluate


@dataclass(frozen=True)
class LoopModel:
    """Linearised guidance loop of one law variant on a robot.

    Parameters
    ----------
    variant : str
        Law variant ``"11"`` … ``"22"``.
    wheelbase : float
        The controller's wheelbase L [m].
    steer_lag : float
        Steering-servo time constant τ [s] (0 = none).
    period : float or None
        Control period T [s] of the zero-order-hold law; ``None`` skips the discrete check.
    domain : str
        ``"time"`` (decay in 1/s) or ``"distance"`` (decay in 1/m, s = |v| μ).
    wheelbase_plant : float or None
        The vehicle's nominal wheelbase L′ [m]; ``None`` = the controller's.
    """

    variant: str
    wheelbase: float
    steer_lag: float = 0.0
    period: float | None = None
    domain: str = "time"
    wheelbase_plant: float | None = None

    def coefficients(self, a, b, c, v, wheelbase_plant=None):
        """Closed-loop cubic (1, p2, p1, p0) at gains (a, b, c), speed v [m/s], plant L′ [m]."""
        lp = wheelbase_plant
        if lp is None:
            lp = self.wheelbase if self.wheelbase_plant is None else self.wheelbase_plant
        return coefficient_function(self.variant)(a, b, c, v, self.wheelbase, lp)

    def metrics(self, a, b, c, v, wheelbase_plant=None, which=None):
        """Every criterion at once, broadcasting over gains, speeds and L′.

        Parameters
        ----------
        a, b, c, v, wheelbase_plant : array_like
            Gains, speed [m/s] and plant wheelbase [m] (``None`` = the controller's).
        which : set of str, optional
            Subset of the groups ``"poles"``, ``"discrete"``, ``"margins"`` to compute
            (Hurwitz is always computed); default all.

        Returns
        -------
        dict of ndarray
            ``stable``, ``gm_low``, ``zeta``, ``decay`` (1/s or 1/m), ``poles``;
            ``radius``, ``zeta_d``, ``decay_d`` (discrete, when a period is set);
            ``pm_deg``, ``wc``, ``delay_margin``, ``pm_pose_deg``, ``wc_pose``,
            ``delay_margin_pose`` (see :func:`tricycle_workbench.design.margins.loop_margins`).
        """
        which = {"poles", "discrete", "margins"} if which is None else set(which)
        p = self.coefficients(a, b, c, v, wheelbase_plant)
        tau = self.steer_lag
        out = {
            "stable": mg.is_stable(p, tau),
            "gm_low": mg.gain_reduction_margin(p, tau),
        }
        speed = np.abs(np.asarray(v, dtype=float)) if self.domain == "distance" else None
        if "poles" in which:
            poles = mg.closed_loop_poles(p, tau)
            out["poles"] = poles
            out["zeta"], out["decay"] = mg.damping_and_decay(poles, speed)
        if "discrete" in which and self.period:
            z = mg.discrete_poles(p, tau, self.period)
            out["zeta_d"], out["decay_d"], out["radius"] = mg.discrete_damping_and_decay(
                z, self.period, speed
            )
        if "margins" in which:
            out.update(mg.loop_margins(p, tau))
        return out


def _p_polys_in(model, gains_at, x_of_t, lp=None, nodes=_NODES, vander_inv=_VANDER_INV):
    """Fit p2, p1, p0 as exact degree-4 polynomials in t from values at interior nodes."""
    v = x_of_t(nodes)  # (..., 5)
    a, b, c = gains_at(v)
    p = model.coefficients(a, b, 0.0 if c is None else c, v, lp)  # (..., 5, 4)
    coef = np.einsum("ij,...jk->...ik", vander_inv, p)  # (..., 5 powers, 4)
    # rounding of the fit leaves ~1e-16 where a coefficient is exactly zero (e.g. the gains
    # vanish at v = 0 in the distance domain): clean it so that such roots stay exact
    size = np.max(np.abs(coef), axis=-2, keepdims=True)
    coef = np.where(np.abs(coef) <= 1e-11 * size, 0.0, coef)
    return coef[..., 1], coef[..., 2], coef[..., 3]


def fixed_gain_intervals(model, a, b, c, v, wheelbase_plant=None):
    """Open speed intervals on which the FIXED gains of entries are stable (exact, vectorised).

    Parameters
    ----------
    model : LoopModel
    a, b, c : array_like, shape (m,)
        The entries' gains (``c`` None/ignored for the simple law).
    v : array_like, shape (m,)
        The entries' speeds [m/s].
    wheelbase_plant : float, optional
        Plant wheelbase L′ [m].

    Returns
    -------
    lo, hi : ndarray (m,)
        Bounds [m/s] of the stable interval containing v (may be ±inf); when the gains are
        unstable at v, the stable interval nearest to v on the same side of zero (so that
        ``lo < v < hi`` is false), or NaN when there is none. The bounds are the real roots of
        the Hurwitz polynomials in v (the Routh boundaries).
    """
    v = np.atleast_1d(np.asarray(v, dtype=float))
    m = v.size
    scale = np.maximum(np.abs(v), 1e-3)
    aa = np.broadcast_to(np.asarray(a, dtype=float), (m,))[:, None]
    bb = np.broadcast_to(np.asarray(b, dtype=float), (m,))[:, None]
    cc = np.broadcast_to(np.asarray(0.0 if c is None else c, dtype=float), (m,))[:, None]

    def x_of_t(u):
        return scale[:, None] * u  # nodes at −1.6 … +1.6 |v|, one at v = 0

    def gains_at(vv):
        return (np.broadcast_to(g, vv.shape) for g in (aa, bb, cc))

    p2, p1, p0 = _p_polys_in(
        model,
        lambda vv: tuple(gains_at(vv)),
        x_of_t,
        wheelbase_plant,
        _U_NODES,
        _U_VANDER_INV,
    )
    edges, ok = mg.stable_subintervals_batch((p2, p1, p0), model.steer_lag)
    lo, hi = np.full(m, np.nan), np.full(m, np.nan)
    for i in range(m):
        found = []
        for t0, t1 in mg.intervals_of(edges[i], ok[i]):
            v0, v1 = (scale[i] * t if np.isfinite(t) else t for t in (t0, t1))
            v0, v1 = (0.0 if abs(x) < 1e-9 * scale[i] else float(x) for x in (v0, v1))
            if v0 < v[i] < v1:
                found = [(-1.0, v0, v1)]
                break
            if (v[i] > 0 and v0 >= 0.0) or (v[i] < 0 and v1 <= 0.0):
                found.append((min(abs(v[i] - v0), abs(v[i] - v1)), v0, v1))
        if found:
            _, lo[i], hi[i] = min(found)
    return lo, hi


def fixed_gain_interval(model, a, b, c, v, wheelbase_plant=None):
    """Open speed interval on which the FIXED gains of one entry are stable (exact).

    Parameters
    ----------
    model : LoopModel
    a, b, c : float
        The entry's gains (``c`` None/ignored for the simple law).
    v : float
        The entry's speed [m/s].
    wheelbase_plant : float, optional
        Plant wheelbase L′ [m].

    Returns
    -------
    (float, float)
        As one row of :func:`fixed_gain_intervals`.
    """
    lo, hi = fixed_gain_intervals(model, [a], [b], None if c is None else [c], [v], wheelbase_plant)
    return float(lo[0]), float(hi[0])


def envelope_pieces(speeds, speed_tolerance):
    """Split a table's speed envelope where the schedule changes form.

    Parameters
    ----------
    speeds : array_like
        Entry speeds [m/s], sorted ascending.
    speed_tolerance : float
        Relative widening of each direction's range beyond its last entry.

    Returns
    -------
    list of (float, float, str)
        Pieces (v_lo, v_hi, kind) ordered by speed; ``kind`` is ``"toward zero"`` (held
        between zero and the entry nearest zero, open at 0), ``"between entries"`` or
        ``"beyond"`` (held past the last entry, up to tolerance). Zero speed itself is never
        inside the envelope (the loop is not asymptotically stable at standstill).
    """
    speeds = np.asarray(speeds, dtype=float)
    pieces = []
    neg, pos = speeds[speeds < 0], speeds[speeds > 0]
    has_zero = bool(np.any(speeds == 0))
    if neg.size:
        lo = neg[0] * (1.0 + speed_tolerance)
        if lo < neg[0]:
            pieces.append((float(lo), float(neg[0]), "beyond"))
        for v0, v1 in itertools.pairwise(neg):
            pieces.append((float(v0), float(v1), "between entries"))
        pieces.append((float(neg[-1]), 0.0, "between entries" if has_zero else "toward zero"))
    if pos.size:
        pieces.append((0.0, float(pos[0]), "between entries" if has_zero else "toward zero"))
        for v0, v1 in itertools.pairwise(pos):
            pieces.append((float(v0), float(v1), "between entries"))
        hi = pos[-1] * (1.0 + speed_tolerance)
        if hi > pos[-1]:
            pieces.append((float(pos[-1]), float(hi), "beyond"))
    return pieces


def piece_polynomials(model, schedule, pieces):
    """p2, p1, p0 of the scheduled gains as polynomials in t ∈ [0, 1] on each piece.

    Parameters
    ----------
    model : LoopModel
    schedule : callable
        ``schedule(v) -> (a, b, c)`` vectorised (the table's schedule rule).
    pieces : list of (v_lo, v_hi, kind)

    Returns
    -------
    tuple of ndarray (m, 5)
        Coefficients (highest power first) of p2(t), p1(t), p0(t) with v = s + t (e − s), where
        (s, e) = (v_lo, v_hi), or (v_hi, v_lo) for a piece that ends at v = 0, so that t = 0 is
        always the zero-speed end (roots there stay exact).
    """
    s, e = _oriented(pieces)
    return _p_polys_in(model, schedule, lambda t: s[:, None] + t * (e - s)[:, None])


def _oriented(pieces):
    v0 = np.array([p[0] for p in pieces], dtype=float)
    v1 = np.array([p[1] for p in pieces], dtype=float)
    at_zero = v1 == 0.0
    return np.where(at_zero, v1, v0), np.where(at_zero, v0, v1)


def schedule_unstable_ranges(model, schedule, pieces):
    """Exact speed ranges of the envelope where the scheduled gains are unstable.

    Returns
    -------
    list of (float, float)
        Maximal unstable speed ranges [m/s] (merged across pieces), from the real roots of
        the Hurwitz polynomials on each piece.
    """
    if not pieces:
        return []
    p2, p1, p0 = piece_polynomials(model, schedule, pieces)
    edges, ok = mg.stable_subintervals_batch((p2, p1, p0), model.steer_lag, 0.0, 1.0)
    bad_sub = ~ok & (edges[:, 1:] > edges[:, :-1])
    bad = []
    s, e = _oriented(pieces)
    for i in np.flatnonzero(bad_sub.any(axis=1)):
        for j in np.flatnonzero(bad_sub[i]):
            t0, t1 = edges[i, j], edges[i, j + 1]
            x0, x1 = s[i] + t0 * (e[i] - s[i]), s[i] + t1 * (e[i] - s[i])
            bad.append((float(min(x0, x1)), float(max(x0, x1))))
    return merge_ranges(bad)


def merge_ranges(ranges, tol=1e-12):
    """Sort and merge overlapping or touching (lo, hi) ranges."""
    out = []
    for lo, hi in sorted((min(r), max(r)) for r in ranges):
        if out and lo <= out[-1][1] + tol * max(1.0, abs(lo)):
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def _golden(f, a, b, iters):
    """Vectorised golden-section minimisation of ``f`` on brackets [a, b] (arrays)."""
    c = b - _GOLD * (b - a)
    d = a + _GOLD * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        left = fc < fd
        a, b = np.where(left, a, c), np.where(left, d, b)
        c_new = np.where(left, b - _GOLD * (b - a), d)
        d_new = np.where(left, c, a + _GOLD * (b - a))
        x = np.where(left, c_new, d_new)
        fx = f(x)
        fc, fd = np.where(left, fx, fd), np.where(left, fc, fx)
        c, d = c_new, d_new
    take_c = fc <= fd
    return np.where(take_c, fc, fd), np.where(take_c, c, d)


def _finite(values):
    return np.nan_to_num(np.asarray(values, dtype=float), nan=np.inf)


def sweep_grid(pieces, samples=16, t_min=1e-3):
    """Sample speeds of a sweep over envelope pieces (shared by several criteria).

    Parameters
    ----------
    pieces : list of (v_lo, v_hi, kind)
    samples : int
        Points per piece, ends included.
    t_min : float
        Pieces with an end at v = 0 are sampled from t_min of their length away from zero (the
        envelope is open at 0).

    Returns
    -------
    dict
        ``t`` (m, samples) fractions from the piece's start, ``v`` (m, samples) speeds [m/s],
        ``start``, ``end`` (m,) the piece's ends oriented so that t = 0 is at zero speed, if any.
    """
    start, end = _oriented(pieces)
    lo_t = np.where(start == 0.0, t_min, 0.0)
    t = np.linspace(0.0, 1.0, samples)
    tt = lo_t[:, None] + t[None, :] * (1.0 - lo_t[:, None])
    return {"t": tt, "v": start[:, None] + tt * (end - start)[:, None], "start": start, "end": end}


def refine_on_pieces(fn, grid, values, iters=24, refine=8, include=None):
    """Refine a sweep's minimum by golden section on the brackets of the worst pieces.

    Parameters
    ----------
    fn : callable
        ``fn(v) -> ndarray`` (NaN counts as +inf).
    grid : dict
        From :func:`sweep_grid`.
    values : ndarray (m, samples)
        ``fn`` on ``grid["v"]``.
    iters, refine : int
        Golden-section iterations; number of pieces refined.
    include : ndarray of bool (m,), optional
        Pieces that count (default all).

    Returns
    -------
    (float, float, int)
        (worst value, speed where it occurs [m/s], index of the piece); (inf, nan, −1) when
        no piece counts.
    """
    tt, start, end = grid["t"], grid["start"], grid["end"]
    val = _finite(values).copy()
    m, samples = val.shape
    if include is not None:
        val[~np.asarray(include, dtype=bool)] = np.inf
    if include is not None and not np.any(include):
        return np.inf, np.nan, -1
    rows = np.arange(m)
    k = np.argmin(val, axis=1)
    best, t_best = val[rows, k], tt[rows, k]
    order = np.argsort(best, kind="stable")[: max(1, refine)]
    if include is not None:
        order = order[np.asarray(include, dtype=bool)[order]]
    if order.size:
        a = tt[order, np.clip(k[order] - 1, 0, samples - 1)]
        b = tt[order, np.clip(k[order] + 1, 0, samples - 1)]
        s0, s1 = start[order], end[order]
        f_ref, t_ref = _golden(lambda tv: _finite(fn(s0 + tv * (s1 - s0))), a, b, iters)
        better = f_ref < best[order]
        best[order] = np.where(better, f_ref, best[order])
        t_best[order] = np.where(better, t_ref, t_best[order])
    i = int(np.argmin(best))
    return float(best[i]), float(start[i] + t_best[i] * (end[i] - start[i])), i


def minimise_on_pieces(fn, pieces, samples=16, iters=24, refine=8, t_min=1e-3):
    """Minimum of a vectorised scalar function of speed over the envelope pieces.

    A sweep of ``samples`` points per piece (:func:`sweep_grid`), then golden-section
    refinement on the bracket around the sampled minimum of the ``refine`` worst pieces
    (:func:`refine_on_pieces`).

    Returns
    -------
    (float, float, int)
        (worst value, speed where it occurs [m/s], index of the piece).
    """
    if not pieces:
        return np.inf, np.nan, -1
    grid = sweep_grid(pieces, samples, t_min)
    return refine_on_pieces(fn, grid, fn(grid["v"]), iters, refine)


def minimise_on_interval(fn, lo, hi, samples=9, iters=24):
    """Minimum of ``fn`` over [lo, hi] for a batch of problems (sweep + golden section).

    Parameters
    ----------
    fn : callable
        ``fn(x) -> ndarray`` with x of shape (m, k): one row per problem.
    lo, hi : array_like, shape (m,)
        Bounds per problem.

    Returns
    -------
    (ndarray (m,), ndarray (m,))
        Minimum value and its argument per problem.
    """
    lo = np.atleast_1d(np.asarray(lo, dtype=float))
    hi = np.atleast_1d(np.asarray(hi, dtype=float))
    t = np.linspace(0.0, 1.0, samples)
    x = lo[:, None] + t[None, :] * (hi - lo)[:, None]
    val = _finite(fn(x))
    rows = np.arange(lo.size)
    k = np.argmin(val, axis=1)
    best, xbest = val[rows, k], x[rows, k]
    a = x[rows, np.clip(k - 1, 0, samples - 1)]
    b = x[rows, np.clip(k + 1, 0, samples - 1)]
    f_ref, x_ref = _golden(lambda xv: _finite(fn(xv[:, None]))[:, 0], a, b, iters)
    better = f_ref < best
    return np.where(better, f_ref, best), np.where(better, x_ref, xbest)
