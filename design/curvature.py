"""Curved paths (SPEC §4.3): Frenet error dynamics, steady-arc references, the simple law's
curvature feedforward, and the linearised closed loop about a steady arc as a function of κ.

Everything is derived symbolically (sympy) from :mod:`plant.kinematics` evaluated with
``xp=sympy``; the numeric helpers are lambdified from those expressions and broadcast over
any shape of gains, speeds and curvatures.

Frenet error coordinates of a guide point G at distance ``l`` ahead of O on the chassis axis
(``l = L`` for C, ``l = 0`` for O), measured from the projection of G on the path:
ε = signed lateral offset of G (left of the chassis-forward direction positive), ξ = ψ − θ_p
(θ_p the chassis-forward path direction at the projection), γ the steering angle, κ the path
curvature relative to the chassis-forward direction (SPEC §4.1; in reverse travel the sign of
κ flips with respect to the direction of travel), v the signed speed of C::

    ε̇ = u_x sin ξ + u_y cos ξ,   ṡ = (u_x cos ξ − u_y sin ξ) / (1 − κ ε),
    ξ̇ = (v/L) sin γ − κ ṡ,       γ̇ = u,
    (u_x, u_y) = (v cos γ, l (v/L) sin γ)   (velocity of G in the chassis frame).

Findings of the derivation (tests re-derive them independently):

- Steady arc references for a guide point at ``l``: ``ξ_ref = −asin(κ l)``,
  ``tan γ_ref = L κ / sqrt(1 − κ² l²)``; for C this is ``sin γ_ref = κ L``, ``ξ_ref = −γ_ref``
  (ξ_r,ref = 0), for O ``tan γ_ref = κ L``, ``ξ_ref = 0`` — as SPEC §4.3 states.
- Simple law (20)–(22), exact variant, with the feedforward ``+κ v cos ξ_r / (1 − κ ε_C)``: the
  (ε_C, ξ_r) dynamics are exactly ``ε̇_C = v sin ξ_r``, ``ξ̇_r = −a ε_C − b ξ_r`` on any path
  (κ-independent, confirmed), but the zero-dynamics pole moves from ``−v/L`` to
  ``−(v/L) cos γ_ref``. The linear variant ``−(v/L) γ`` with the same feedforward is NOT
  κ-independent: it settles at ``ε_C ≠ 0`` on an arc (:func:`simple_law_arc_equilibrium`).
- General law with references, guide O (11): the polynomial about the arc is
  ``s³ + c s² + (b v / (L cos γ_ref) + v² sin²γ_ref / L²) s + (a v²/L + c v² sin²γ_ref / L²)``;
  guide C (12) ≡ (13): ``s³ + c s² + ((v/L)(b cos γ_ref + a L (1 − cos γ_ref)) + v² sin²γ_ref/L²) s
  + ((v²/L) a cos γ_ref + (v² sin²γ_ref / L²)(c − b + a L))``. So the SPEC's "the s¹ and s⁰
  coefficients gain terms in sin²γ_ref" is right but incomplete: cos γ_ref factors also
  multiply b (and a for C).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.lazy import lazy_module
from tricycle_workbench.design.derivation import LAWS, guide_point_of, law_of
from tricycle_workbench.plant import kinematics

sp = lazy_module("sympy")
optimize = lazy_module("scipy.optimize")

__all__ = [
    "ArcModel",
    "ReferenceProfile",
    "arc_closed_loop",
    "arc_coefficients",
    "arc_law",
    "arc_poles",
    "arc_reference",
    "arc_reference_symbolic",
    "frenet_rates",
    "gains_for_arc",
    "pole_shift",
    "reference_profile",
    "reference_rate_symbolic",
    "replace_poles",
    "simple_feedforward",
    "simple_feedforward_symbolic",
    "simple_law_arc_equilibrium",
    "straight_coefficients",
    "symbols",
    "table_pole_shift",
]

_GENERAL = tuple(v for v in LAWS if law_of(v) == "general")
_SIMPLE = tuple(v for v in LAWS if law_of(v) == "simple")


@functools.lru_cache(maxsize=1)
def symbols():
    """The sympy symbols used by every expression of this module.

    Returns
    -------
    dict
        name -> Symbol for ``eps, xi, gamma, u, v, L, l, kappa, a, b, c, s`` (v and κ real,
        L, l, a, c positive where physical; b real because it takes the sign of v).
    """
    real = {"real": True}
    pos = {"positive": True}
    return {
        "eps": sp.Symbol("epsilon", **real),
        "xi": sp.Symbol("xi", **real),
        "gamma": sp.Symbol("gamma", **real),
        "u": sp.Symbol("u", **real),
        "v": sp.Symbol("v", **real),
        "L": sp.Symbol("L", **pos),
        "l": sp.Symbol("ell", nonnegative=True),
        "kappa": sp.Symbol("kappa", **real),
        "a": sp.Symbol("a", **real),
        "b": sp.Symbol("b", **real),
        "c": sp.Symbol("c", **real),
        "s": sp.Symbol("s"),
    }


def _offset_symbol(guide_point):
    sy = symbols()
    if guide_point == "C":
        return sy["L"]
    if guide_point == "O":
        return sp.Integer(0)
    if guide_point is None:
        return sy["l"]
    raise input_error("design.curvature", "guide_point", guide_point, '"C", "O" or None')


def frenet_rates(guide_point=None):
    """Frenet error rates of a guide point, built from :mod:`plant.kinematics` with sympy.

    Parameters
    ----------
    guide_point : {"C", "O", None}
        Guided point; ``None`` keeps the symbolic offset ``l`` (symbol ``ell``).

    Returns
    -------
    tuple of sympy expressions
        ``(ε̇ [m/s], ξ̇ [rad/s], ṡ [m/s])`` in the symbols of :func:`symbols`; γ̇ = u.
    """
    sy = symbols()
    eps, xi, gamma, v, L, kappa = (sy[k] for k in ("eps", "xi", "gamma", "v", "L", "kappa"))
    l = _offset_symbol(guide_point)
    ux, uy = kinematics.point_velocity_chassis(gamma, v, l, L, xp=sp)
    tangential = ux * sp.cos(xi) - uy * sp.sin(xi)
    normal = ux * sp.sin(xi) + uy * sp.cos(xi)
    s_dot = tangential / (1 - kappa * eps)
    xi_dot = kinematics.heading_rate(gamma, v, L, xp=sp) - kappa * s_dot
    return sp.simplify(normal), sp.simplify(xi_dot), sp.simplify(s_dot)


def arc_reference_symbolic(guide_point=None):
    """Steady-arc references ``(γ_ref, ξ_ref)`` as sympy expressions of κ, L (and l).

    Derived from the instantaneous centre of rotation: G moves on a circle of radius
    ``1/|κ|`` about the ICR, which lies on the rear axle at ``L / tan γ`` from O. The tests
    check that these values make ε̇ and ξ̇ of :func:`frenet_rates` vanish at ε = 0.

    Parameters
    ----------
    guide_point : {"C", "O", None}

    Returns
    -------
    tuple of sympy expressions
        ``(γ_ref [rad], ξ_ref [rad])``.
    """
    sy = symbols()
    L, kappa = sy["L"], sy["kappa"]
    if guide_point == "C":
        return sp.asin(kappa * L), -sp.asin(kappa * L)
    if guide_point == "O":
        return sp.atan(kappa * L), sp.Integer(0)
    l = _offset_symbol(guide_point)
    return sp.atan(L * kappa / sp.sqrt(1 - kappa**2 * l**2)), -sp.asin(kappa * l)


def arc_reference(kappa, wheelbase, guide_point, guide_offset=None):
    """Numeric steady-arc references (vectorised over κ).

    Parameters
    ----------
    kappa : float or array_like
        Path curvature relative to the chassis-forward direction [1/m].
    wheelbase : float
        Controller wheelbase L [m].
    guide_point : {"C", "O"}
        Guided point (sets the offset l = L or 0 unless ``guide_offset`` is given).
    guide_offset : float, optional
        Offset l of the guided point ahead of O [m].

    Returns
    -------
    tuple of ndarray
        ``(γ_ref [rad], ξ_ref [rad])``.

    Raises
    ------
    TricycleInputError
        When ``|κ l| >= 1`` (the arc is tighter than the guide point can follow).
    """
    k = np.asarray(kappa, dtype=float)
    if guide_offset is None:
        if guide_point not in ("C", "O"):
            raise input_error("arc_reference", "guide_point", guide_point, '"C" or "O"')
        guide_offset = wheelbase if guide_point == "C" else 0.0
    kl = k * guide_offset
    if np.any(np.abs(kl) >= 1.0):
        raise input_error(
            "arc_reference", "kappa", float(np.max(np.abs(k))), f"|kappa| < 1/{guide_offset} m"
        )
    gamma = np.arctan(wheelbase * k / np.sqrt(1.0 - kl**2))
    return gamma, -np.arcsin(kl)


def simple_feedforward_symbolic():
    """The simple law's curvature feedforward ``κ v cos ξ_r / (1 − κ ε_C)`` (sympy).

    It is minus the curvature term of ξ̇_r for guide C (derived, not typed in: the tests
    check that ``ξ̇_r = (v/L) sin γ + u − feedforward``).
    """
    sy = symbols()
    _eps_dot, xi_dot, _ = frenet_rates("C")
    xi_r_dot = sp.simplify(xi_dot + sy["u"])
    ff = sp.simplify(kinematics.heading_rate(sy["gamma"], sy["v"], sy["L"], xp=sp) + sy["u"])
    return sp.simplify(ff - xi_r_dot)


def simple_feedforward(kappa, v, xi_r, eps_c):
    """Numeric simple-law feedforward ``κ v cos ξ_r / (1 − κ ε_C)`` [rad/s] (vectorised).

    Parameters
    ----------
    kappa : array_like
        Curvature at C's projection, chassis-forward sign convention [1/m].
    v : array_like
        Speed of C [m/s].
    xi_r : array_like
        Drive-wheel orientation error [rad].
    eps_c : array_like
        Lateral error of C [m].
    """
    kappa = np.asarray(kappa, dtype=float)
    return kappa * np.asarray(v) * np.cos(xi_r) / (1.0 - kappa * np.asarray(eps_c))


def arc_law(variant, *, exact=False):
    """Steering-rate law on a curved path, as a sympy expression of ``(ε, ξ, γ)`` and κ.

    General law (11)–(13): ``γ̇ = −a ε − b (ξ − ξ_ref) − c (γ − γ_ref)`` written for its guide
    point ((12), (13) with the ``b − a L`` and ``c − b + a L`` coefficients; (13) uses
    ``ξ_r − ξ_r,ref``). Simple law (20)–(22) (guide C): the straight-line law plus
    :func:`simple_feedforward_symbolic`; ``exact`` uses ``(v/L) sin γ`` for the ``(v/L) γ``
    term. (22) guides O (as in :mod:`design.derivation`): ``−a ε_O − (b + aL)(ξ − ξ_ref)
    − b (γ − γ_ref) − (v/L)(g(γ) − g(γ_ref))`` with the O references and g = sin or identity.

    Parameters
    ----------
    variant : {"11", "12", "13", "20", "21", "22"}
    exact : bool
        Exact variant of the simple law (ignored by the general law).

    Returns
    -------
    sympy expression
        u [rad/s].
    """
    sy = symbols()
    eps, xi, gamma, v, L, a, b, c = (sy[k] for k in ("eps", "xi", "gamma", "v", "L", "a", "b", "c"))
    if variant in _GENERAL:
        g_ref, x_ref = arc_reference_symbolic(guide_point_of(variant))
        dx, dg = xi - x_ref, gamma - g_ref
        if variant == "11":
            return -a * eps - b * dx - c * dg
        if variant == "12":
            return -a * eps - (b - a * L) * dx - c * dg
        return -a * eps - (b - a * L) * (dx + dg) - (c - b + a * L) * dg
    if variant in _SIMPLE:
        ff = simple_feedforward_symbolic()
        g = sp.sin(gamma) if exact else gamma
        if variant == "20":
            law = -a * eps - b * (xi + gamma) - v / L * g
        elif variant == "21":
            law = -a * eps - b * xi - b * gamma - v / L * g
        else:
            # (22) guides O (design.derivation.guide_point_of): on an arc it tracks the O
            # references of SPEC §4.3 (ξ_ref = 0, tan γ_ref = κ L) instead of a feedforward.
            g_ref, x_ref = arc_reference_symbolic("O")
            g_of = (lambda x: sp.sin(x)) if exact else (lambda x: x)
            return (
                -a * eps
                - (b + a * L) * (xi - x_ref)
                - b * (gamma - g_ref)
                - v / L * (g_of(gamma) - g_of(g_ref))
            )
        return law + ff
    raise input_error("design.curvature", "variant", variant, "one of 11, 12, 13, 20, 21, 22")


@dataclass(frozen=True)
class ArcModel:
    """Closed loop of a law about a steady arc (sympy).

    Attributes
    ----------
    variant : str
    exact : bool
    guide_point : str
    states : tuple
        ``(ε, ξ, γ)`` symbols.
    f : sympy.Matrix
        Closed-loop nonlinear right-hand side (ε̇, ξ̇, γ̇).
    equilibrium : tuple
        ``(0, ξ_ref, γ_ref)`` in terms of κ, L.
    A : sympy.Matrix
        Jacobian of ``f`` at the equilibrium, as a function of κ.
    char_poly : sympy.Poly
        ``det(s I − A)`` in s, monic.
    coefficients : tuple
        Its coefficients, highest power first.
    symbols : dict
    """

    variant: str
    exact: bool
    guide_point: str
    states: tuple
    f: sp.Matrix
    equilibrium: tuple
    A: sp.Matrix
    char_poly: sp.Poly
    coefficients: tuple
    symbols: dict = field(repr=False)


@functools.cache
def arc_closed_loop(variant, *, exact=False):
    """Derive the closed loop about a steady arc and its κ-dependent polynomial.

    For the simple law (20), (21) the equilibrium ``ε_C = 0`` exists only with ``exact=True``;
    with the linear variant use :func:`simple_law_arc_equilibrium` (numeric) instead.

    Parameters
    ----------
    variant : {"11", "12", "13", "20", "21", "22"}
    exact : bool

    Returns
    -------
    ArcModel

    Raises
    ------
    TricycleInputError
        Simple law with ``exact=False`` (no closed-form equilibrium on an arc).
    """
    if variant in ("20", "21") and not exact:
        raise input_error(
            "arc_closed_loop",
            "exact",
            exact,
            "exact=True for the simple law (the linear variant has an offset equilibrium on "
            "an arc: see simple_law_arc_equilibrium)",
        )
    sy = symbols()
    guide = guide_point_of(variant) if variant in LAWS else None
    u = arc_law(variant, exact=exact)
    eps_dot, xi_dot, _ = frenet_rates(guide)
    states = (sy["eps"], sy["xi"], sy["gamma"])
    f = sp.Matrix([eps_dot, xi_dot, u])
    g_ref, x_ref = arc_reference_symbolic(guide)
    eq = (sp.Integer(0), x_ref, g_ref)
    sub = dict(zip(states, eq, strict=True))
    A = f.jacobian(states).subs(sub)
    A = A.applyfunc(lambda e: sp.simplify(sp.expand_trig(e)))
    s = sy["s"]
    poly = sp.Poly(sp.expand((s * sp.eye(3) - A).det()), s)
    coeffs = tuple(sp.simplify(cf) for cf in poly.all_coeffs())
    return ArcModel(variant, exact, guide, states, f, eq, A, poly, coeffs, sy)


@functools.cache
def _coefficient_function(variant, exact):
    model = arc_closed_loop(variant, exact=exact)
    sy = model.symbols
    args = [sy[k] for k in ("a", "b", "c", "v", "L", "kappa")]
    return sp.lambdify(args, list(model.coefficients[1:]), modules="numpy")


def _c_or_nan(c):
    return np.nan if c is None else c


def arc_coefficients(variant, a, b, c, v, wheelbase, kappa, *, exact=True):
    """Monic characteristic coefficients about a steady arc (vectorised, broadcasting).

    Parameters
    ----------
    variant : str
    a, b, c : array_like
        Gains (c ignored, may be None, for the simple law).
    v : array_like
        Speed of C [m/s].
    wheelbase : float
        L [m].
    kappa : array_like
        Curvature (chassis-forward convention) [1/m].
    exact : bool
        Exact variant (required True for the simple law).

    Returns
    -------
    ndarray (..., 4)
        ``[1, c2, c1, c0]``.
    """
    fn = _coefficient_function(variant, bool(exact) if variant in _SIMPLE else False)
    # (the general law has no exact variant: its law has no trigonometric term)
    c = 0.0 if variant in _SIMPLE else _c_or_nan(c)
    arrs = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (a, b, c, v, kappa)))
    out = [
        np.broadcast_to(np.asarray(x, dtype=float), arrs[0].shape)
        for x in fn(arrs[0], arrs[1], arrs[2], arrs[3], float(wheelbase), arrs[4])
    ]
    return np.stack([np.ones(arrs[0].shape), *out], axis=-1)


def straight_coefficients(variant, a, b, c, v, wheelbase):
    """Coefficients on a straight line (κ = 0) of :func:`arc_coefficients` (same law)."""
    return arc_coefficients(variant, a, b, c, v, wheelbase, 0.0, exact=True)


def _roots(coeffs):
    coeffs = np.asarray(coeffs, dtype=float)
    n = coeffs.shape[-1] - 1
    comp = np.zeros((*coeffs.shape[:-1], n, n))
    comp[..., 0, :] = -coeffs[..., 1:] / coeffs[..., :1]
    comp[..., np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.sort(np.linalg.eigvals(comp), axis=-1)


def arc_poles(variant, a, b, c, v, wheelbase, kappa, *, exact=True):
    """Closed-loop poles about a steady arc [1/s], sorted (real part, then imaginary).

    Returns
    -------
    complex ndarray (..., 3)
    """
    return _roots(arc_coefficients(variant, a, b, c, v, wheelbase, kappa, exact=exact))


def pole_shift(variant, a, b, c, v, wheelbase, kappa, *, exact=True):
    """Poles on a straight line and on an arc of curvature κ, for the same gains.

    Returns
    -------
    tuple of complex ndarray (..., 3)
        ``(poles_straight, poles_arc)`` [1/s], each sorted.
    """
    return (
        arc_poles(variant, a, b, c, v, wheelbase, 0.0, exact=exact),
        arc_poles(variant, a, b, c, v, wheelbase, kappa, exact=exact),
    )


def table_pole_shift(table, kappa, *, exact=True):
    """Pole shift of every entry of a gain table on an arc of curvature κ.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
        Any object with ``variant``, ``wheelbase``, ``speeds``, ``a``, ``b``, ``c``.
    kappa : float or array_like
        Curvature(s) of the design's arcs [1/m]; broadcast against the table's speeds, e.g.
        pass ``kappa[:, None]`` for a (k, n) result.

    Returns
    -------
    tuple of complex ndarray
        ``(poles_straight, poles_arc)``.
    """
    c = None if table.c is None else np.asarray(table.c)
    return pole_shift(
        table.variant,
        np.asarray(table.a),
        np.asarray(table.b),
        c,
        np.asarray(table.speeds),
        table.wheelbase,
        kappa,
        exact=exact,
    )


@functools.cache
def _replacement_function(variant):
    # The κ-dependent coefficients are linear in (a, b, c): coeffs = M(v, L, κ) [a, b, c] - r.
    model = arc_closed_loop(variant)
    sy = model.symbols
    M, r = sp.linear_eq_to_matrix(list(model.coefficients[1:]), [sy[k] for k in "abc"])
    args = [sy["v"], sy["L"], sy["kappa"]]
    return sp.lambdify(args, [list(M), list(r)], modules="numpy")


def replace_poles(variant, poles, v, wheelbase, kappa, domain="time"):
    """Re-place the poles of the general law on an arc: gains as a function of (v, κ).

    Solves the (linear in a, b, c) κ-dependent polynomial of :func:`arc_closed_loop` for the
    requested poles, so that the closed loop about the arc has exactly these poles.

    Parameters
    ----------
    variant : {"11", "12", "13"}
    poles : sequence of 3 complex
        One real pole and a conjugate pair (or three reals); 1/s (time) or 1/m (distance).
    v : array_like
        Speeds [m/s] (non-zero).
    wheelbase : float
        L [m].
    kappa : array_like
        Curvature [1/m], broadcast against v.
    domain : {"time", "distance"}
        Distance-domain poles are scaled by |v|.

    Returns
    -------
    tuple of ndarray
        ``(a, b, c)``.
    """
    if variant not in _GENERAL:
        raise input_error(
            "replace_poles",
            "variant",
            variant,
            "a general-law variant (11, 12, 13); the simple law with feedforward has "
            "κ-independent error dynamics, nothing to re-place",
        )
    if domain not in ("time", "distance"):
        raise input_error("replace_poles", "domain", domain, '"time" or "distance"')
    p = np.asarray([complex(x) for x in poles])
    if p.shape != (3,) or np.any(p.real >= 0):
        raise input_error("replace_poles", "poles", list(poles), "3 poles with negative real part")
    v = np.asarray(v, dtype=float)
    scale = np.abs(v)[..., None] if domain == "distance" else np.ones_like(v)[..., None]
    pv = p * scale
    coeffs = np.real(
        np.stack(
            [
                -pv.sum(axis=-1),
                pv[..., 0] * pv[..., 1] + pv[..., 0] * pv[..., 2] + pv[..., 1] * pv[..., 2],
                -pv.prod(axis=-1),
            ]
        )
    )
    return _solve_gains(variant, np.moveaxis(coeffs, 0, -1), v, wheelbase, kappa)


def _solve_gains(variant, coeffs, v, wheelbase, kappa):
    """Solve the κ-dependent coefficients (..., 3) = [c2, c1, c0] for (a, b, c)."""
    fn = _replacement_function(variant)
    v = np.asarray(v, dtype=float)
    kappa = np.asarray(kappa, dtype=float)
    shape = np.broadcast_shapes(v.shape, kappa.shape, coeffs.shape[:-1])
    m_flat, r = fn(np.broadcast_to(v, shape), float(wheelbase), np.broadcast_to(kappa, shape))
    m = np.stack([np.broadcast_to(np.asarray(x, dtype=float), shape) for x in m_flat], axis=-1)
    m = m.reshape((*shape, 3, 3))
    rhs = np.stack([np.broadcast_to(np.asarray(x, dtype=float), shape) for x in r], axis=-1)
    rhs = rhs + np.broadcast_to(coeffs, (*shape, 3))
    x = np.linalg.solve(m, rhs[..., None])[..., 0]
    return x[..., 0], x[..., 1], x[..., 2]


def gains_for_arc(variant, a, b, c, v, wheelbase, kappa):
    """General-law gains that keep, about an arc κ, the straight-line poles of (a, b, c).

    The curvature compensation of the gain schedule: the straight-line design's polynomial
    ``s³ + c s² + (b v/L) s + a v²/L`` is re-placed on the κ-dependent polynomial of
    :func:`arc_closed_loop` (a linear solve, vectorised).

    Parameters
    ----------
    variant : {"11", "12", "13"}
    a, b, c : array_like
        Straight-line gains at speed v.
    v : array_like
        Speed [m/s] (non-zero).
    wheelbase : float
        L [m].
    kappa : array_like
        Curvature (chassis-forward convention) [1/m].

    Returns
    -------
    tuple of ndarray
        ``(a', b', c')``.
    """
    if variant not in _GENERAL:
        raise input_error("gains_for_arc", "variant", variant, "a general-law variant")
    d = straight_coefficients(variant, a, b, c, v, wheelbase)[..., 1:]
    return _solve_gains(variant, d, v, wheelbase, kappa)


def simple_law_arc_equilibrium(kappa, a, v, wheelbase):
    """Equilibrium of the LINEAR simple law (20) with feedforward on an arc (numeric).

    With ``−(v/L) γ`` instead of ``−(v/L) sin γ``, the steady state has ξ_r = 0,
    ``sin γ = κ L / (1 − κ ε_C)`` and ``a ε_C = (v/L)(sin γ − γ)``: the C point runs off the
    path by ε_C. Solved by bracketing on γ.

    Parameters
    ----------
    kappa : float
        Curvature [1/m].
    a : float
        Gain a [1/(m s)].
    v : float
        Speed [m/s] (> 0).
    wheelbase : float
        L [m].

    Returns
    -------
    tuple of float
        ``(ε_C [m], γ [rad])``.
    """

    def eps_of(g):
        return v / (a * wheelbase) * (np.sin(g) - g)

    def resid(g):
        return np.sin(g) * (1.0 - kappa * eps_of(g)) - kappa * wheelbase

    if kappa == 0.0:
        return 0.0, 0.0
    g0 = float(np.arcsin(np.clip(kappa * wheelbase, -1, 1)))
    lo, hi = sorted((0.0, float(np.sign(kappa)) * (np.pi / 2 - 1e-9)))
    g = optimize.brentq(resid, lo, hi) if resid(lo) * resid(hi) < 0 else g0
    return float(eps_of(g)), float(g)


def reference_rate_symbolic(guide_point):
    """Exact reference of a guide point on ANY path: ``dγ_ref/ds`` (sympy), derived.

    Condition for the guided point to stay on the path (ε ≡ 0) with its lateral velocity
    zero: for C, ξ_r ≡ 0, hence ``ξ̇ + γ̇ = 0`` with ξ = −γ; for O, ξ ≡ 0 hence
    ``tan γ = κ L`` at every s. Dividing γ̇ by ṡ gives a law in arc length. The steady-arc
    values of :func:`arc_reference_symbolic` are the fixed points (C) or the values (O) of
    this reference; on clothoids and at curvature jumps they are not the reference: for C the
    reference is the first-order filter ``dγ/ds = κ − sin γ / L`` of the curvature (distance
    constant L, continuous through curvature jumps); for O it is ``atan(κ L)``, whose
    derivative ``L κ' / (1 + κ² L²)`` is a Dirac at a curvature jump (SPEC §4.3).

    Parameters
    ----------
    guide_point : {"C", "O"}

    Returns
    -------
    sympy expression
        ``dγ_ref/ds`` [rad/m]; for O in terms of the symbol ``kappa_s`` (dκ/ds).
    """
    sy = symbols()
    eps, xi, gamma, u, kappa, _L = (sy[k] for k in ("eps", "xi", "gamma", "u", "kappa", "L"))
    _, xi_dot, s_dot = frenet_rates(guide_point)
    if guide_point == "C":
        on_path = {eps: 0, xi: -gamma}
        (u_ref,) = sp.solve(sp.Eq(xi_dot.subs(on_path) + u, 0), u)
        return sp.simplify(u_ref / s_dot.subs(on_path))
    if guide_point == "O":
        kappa_s = sp.Symbol("kappa_s", real=True)
        g_ref = arc_reference_symbolic("O")[0]
        return sp.simplify(sp.diff(g_ref, kappa) * kappa_s)
    raise input_error("reference_rate_symbolic", "guide_point", guide_point, '"C" or "O"')


@dataclass(frozen=True)
class ReferenceProfile:
    """Exact steering/heading reference of a guide point along a path (grid in s).

    Attributes
    ----------
    s : ndarray
        Arc length in the direction of travel [m].
    gamma_ref, xi_ref : ndarray
        References [rad] at ``s``.
    dgamma_ds : ndarray
        ``dγ_ref/ds`` along the direction of travel [rad/m].
    guide_point : str
    """

    s: np.ndarray
    gamma_ref: np.ndarray
    xi_ref: np.ndarray
    dgamma_ds: np.ndarray
    guide_point: str

    def at(self, s):
        """``(γ_ref, ξ_ref, dγ_ref/ds)`` interpolated at arc lengths ``s`` (held at the ends)."""
        return (
            np.interp(s, self.s, self.gamma_ref),
            np.interp(s, self.s, self.xi_ref),
            np.interp(s, self.s, self.dgamma_ds),
        )


def reference_profile(path, wheelbase, guide_point, ds=0.005):
    """Integrate the exact reference of :func:`reference_rate_symbolic` along a path.

    C (forward paths): RK4 on ``dγ/ds = κ − sin γ / L`` from the steady-arc value at the
    start. O (either direction): ``γ_ref = atan(κ_fwd L)`` sampled, with its slope by finite
    differences (a curvature jump becomes a one-cell steering-rate pulse). C on a reversed
    path (the filter would run backwards, unstable) falls back to the steady-arc references.

    Parameters
    ----------
    path : tricycle_workbench.plant.paths.Path
        Any object with ``length``, ``reverse`` and ``curvature(s)`` (direction of travel).
    wheelbase : float
        L [m].
    guide_point : {"C", "O"}
    ds : float
        Grid step [m].

    Returns
    -------
    ReferenceProfile
    """
    n = max(2, math.ceil(path.length / ds) + 1)
    s = np.linspace(0.0, path.length, n)
    sign = -1.0 if path.reverse else 1.0
    k_fwd = sign * np.asarray(path.curvature(s), dtype=float)
    L = float(wheelbase)
    if guide_point == "O":
        g = np.arctan(k_fwd * L)
        return ReferenceProfile(s, g, np.zeros_like(g), np.gradient(g, s), "O")
    if guide_point != "C":
        raise input_error("reference_profile", "guide_point", guide_point, '"C" or "O"')
    if path.reverse:
        g, x = arc_reference(np.clip(k_fwd, -0.999 / L, 0.999 / L), L, "C")
        return ReferenceProfile(s, g, x, np.gradient(g, s), "C")
    # grid nodes on every curvature jump, so that no RK4 step straddles one
    jumps = [j[0] for j in path.curvature_jumps()] if hasattr(path, "curvature_jumps") else []
    s = np.unique(np.concatenate([s, np.asarray(jumps, dtype=float)]))
    n = s.size
    k_fwd = np.asarray(path.curvature(s), dtype=float)
    h = np.diff(s)
    tiny = 1e-9 * max(1.0, path.length)
    k_lo = np.asarray(path.curvature(s[:-1] + tiny), dtype=float)  # just after the node
    k_hi = np.asarray(path.curvature(s[1:] - tiny), dtype=float)  # just before the next
    mid = np.asarray(path.curvature(s[:-1] + 0.5 * h), dtype=float)

    def f(gam, k):
        return k - np.sin(gam) / L

    g = np.empty(n)
    g[0] = math.asin(max(-0.999, min(0.999, k_fwd[0] * L)))
    for i in range(n - 1):  # RK4 with curvature at the ends and midpoint of the step
        k1 = f(g[i], k_lo[i])
        k2 = f(g[i] + 0.5 * h[i] * k1, mid[i])
        k3 = f(g[i] + 0.5 * h[i] * k2, mid[i])
        k4 = f(g[i] + h[i] * k3, k_hi[i])
        g[i + 1] = g[i] + h[i] / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ReferenceProfile(s, g, -g, f(g, k_fwd), "C")
