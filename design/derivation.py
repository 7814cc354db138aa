"""Symbolic derivation of the linearised closed-loop error dynamics (SPEC §2–§4).

Owns the error model of a straight reference line, the guidance laws (11), (12), (13) (general
law) and (20), (21), (22) (simple law), generalised to a guide point G at distance ℓ from O,
their Jacobian at the equilibrium, the characteristic polynomial, and lambdified, vectorised
numeric helpers (:func:`plant_matrices`, :func:`feedback_row`).

Everything is built from :mod:`plant.kinematics` with ``xp=sympy``: the pose rates and the
position of the guide point are the simulator's own functions, the error coordinates are the
projection of the pose on a reference line of arbitrary direction θ_p, and sympy simplifies
θ_p away. Nothing about the closed loop is typed in by hand: that (11)–(13) share the cubic
s³ + c s² + (b v/L) s + a v²/L and that the simple law factors as (s² + b s + a v)(s + v/L) are
results of :func:`derive`, checked by the tests against a numeric linearisation.

Conventions: state x = (ε_O, ξ, γ), input u = γ̇. The plant's wheelbase is ``Lp``; the
controller's is ``L`` (it uses ``L`` in its gains, in ε_G = ε_O + ℓ sin ξ and in the (v/L) γ
terms). With ``mismatch=False`` ``Lp`` is replaced by ``L``.

Generalised guide point (ℓ given): the laws are written so that ℓ = 0 / ℓ = L gives the paper's
form (both variants of a pair are the same law with another default ℓ):

- (11)/(12): γ̇ = −a ε_G − (b − aℓ) ξ − c γ              (ℓ = 0: (11); ℓ = L: (12))
- (13):      γ̇ = −a ε_G − (b − aℓ) ξ_r − (c − b + aℓ) γ
- (20):      γ̇ = −a ε_G − a(L − ℓ) ξ − b ξ_r − (v/L) γ
- (21)/(22): γ̇ = −a ε_G − (b + a(L − ℓ)) ξ − (b + v/L) γ  (ℓ = L: (21); ℓ = 0: (22))

``exact=True`` replaces the kinematic compensation (v/L) γ of the simple law by (v/L) sin γ
(the paper's exact variant of (20), which makes ξ̇_r = −a ε_C − b ξ_r hold exactly); the general
law has no such term, so its exact variant is the law itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.lazy import lazy_module
from tricycle_workbench.plant import kinematics as kin

sp = lazy_module("sympy")

__all__ = [
    "LAWS",
    "DerivedModel",
    "derive",
    "feedback_row",
    "guide_point_of",
    "law_of",
    "plant_matrices",
]

LAWS = {
    "11": "general law, guide O: γ̇ = −a ε_O − b ξ − c γ",
    "12": "general law, guide C, in ξ: γ̇ = −a ε_C − (b − aL) ξ − c γ",
    "13": "general law, guide C, in ξ_r: γ̇ = −a ε_C − (b − aL) ξ_r − (c − b + aL) γ",
    "20": "simple law, guide C: γ̇ = −a ε_C − b ξ_r − (v/L) γ",
    "21": "simple law, guide C, in ξ: γ̇ = −a ε_C − b ξ − (b + v/L) γ",
    "22": "simple law, guide O: γ̇ = −a ε_O − (b + aL) ξ − (b + v/L) γ",
}

_LAW = {"11": "general", "12": "general", "13": "general", "20": "simple", "21": "simple"}
_LAW["22"] = "simple"
_GUIDE = {"11": "O", "12": "C", "13": "C", "20": "C", "21": "C", "22": "O"}


def _check_variant(variant):
    variant = str(variant)
    if variant not in LAWS:
        raise input_error(None, "variant", variant, f"one of {', '.join(LAWS)}")
    return variant


def law_of(variant):
    """``"general"`` or ``"simple"``: the law a variant belongs to.

    Parameters
    ----------
    variant : str
        The paper's equation number, ``"11"`` … ``"22"``.
    """
    return _LAW[_check_variant(variant)]


def guide_point_of(variant):
    """``"C"`` or ``"O"``: the guide point of a variant written in the paper's form."""
    return _GUIDE[_check_variant(variant)]


@dataclass(frozen=True)
class DerivedModel:
    """Result of :func:`derive` (all fields are sympy objects).

    Attributes
    ----------
    variant : str
        The paper's equation number.
    law : str
        ``"general"`` or ``"simple"``.
    states : tuple of sympy.Symbol
        (ε_O, ξ, γ).
    u : sympy.Expr
        The guidance law γ̇ as a function of the states (nonlinear, exact geometry).
    f : sympy.Matrix
        Closed-loop nonlinear right-hand side (3 × 1).
    A : sympy.Matrix
        Jacobian of ``f`` at the equilibrium x = 0 (3 × 3).
    A_plant, B_plant : sympy.Matrix
        Linearised plant (3 × 3, 3 × 1) in (ε_O, ξ, γ) with input u.
    K : sympy.Matrix
        Linearised law as a row (1 × 3): u ≈ −K x.
    char_poly : sympy.Poly
        det(s I − A), monic in s.
    coefficients : tuple of sympy.Expr
        Its coefficients, highest power first (the first is 1).
    symbols : dict
        Name → Symbol for ``a, b, c, v, L, Lp, l, s`` (and ``eps_O, xi, gamma``).
    guide_offset : sympy.Expr
        ℓ used (``L`` or 0 by default, or the symbol ``l`` / a number when given).
    exact, mismatch : bool
        The options the model was derived with.
    """

    variant: str
    law: str
    states: tuple
    u: sp.Expr
    f: sp.Matrix
    A: sp.Matrix
    A_plant: sp.Matrix
    B_plant: sp.Matrix
    K: sp.Matrix
    char_poly: sp.Poly
    coefficients: tuple
    symbols: dict = field(repr=False)
    guide_offset: sp.Expr = 0
    exact: bool = False
    mismatch: bool = False

    def factored(self):
        """The characteristic polynomial, factored over the rationals in its symbols."""
        return sp.factor(self.char_poly.as_expr(), self.symbols["s"])

    def poles(self):
        """Roots of the characteristic polynomial: dict root → multiplicity (sympy.roots)."""
        return sp.roots(self.char_poly)


@cache
def _symbols():
    names = {
        "a": sp.Symbol("a", real=True),
        "b": sp.Symbol("b", real=True),
        "c": sp.Symbol("c", real=True),
        "v": sp.Symbol("v", real=True),
        "L": sp.Symbol("L", positive=True),
        "Lp": sp.Symbol("L_p", positive=True),
        "l": sp.Symbol("ell", real=True),
        "s": sp.Symbol("s"),
        "eps_O": sp.Symbol("epsilon_O", real=True),
        "xi": sp.Symbol("xi", real=True),
        "gamma": sp.Symbol("gamma", real=True),
    }
    return names


@cache
def _error_kinematics():
    """Error rates and guide-point offset, from tricycle_workbench.plant.kinematics with xp=sympy.

    Returns (eps_O_dot, xi_dot, eps_G) as functions of (eps_O, xi, gamma, v, Lp, l).
    """
    S = _symbols()
    eps_o, xi, gamma, v, lp, ell = S["eps_O"], S["xi"], S["gamma"], S["v"], S["Lp"], S["l"]
    theta, along = sp.symbols("theta_p sigma", real=True)
    # Pose of O for a line through the origin with direction theta: along-track sigma,
    # lateral offset eps_O (left positive).
    x_o = along * sp.cos(theta) - eps_o * sp.sin(theta)
    y_o = along * sp.sin(theta) + eps_o * sp.cos(theta)
    psi = theta + xi
    xd, yd, psid = kin.pose_rates(psi, gamma, v, lp, xp=sp)

    def lateral(x, y):  # signed distance to the line, left positive
        return -x * sp.sin(theta) + y * sp.cos(theta)

    eps_o_dot = sp.simplify(sp.expand_trig(lateral(xd, yd)))
    xi_dot = sp.simplify(psid)
    xg, yg = kin.point_on_axis(x_o, y_o, psi, ell, xp=sp)
    eps_g = sp.simplify(sp.expand_trig(lateral(xg, yg)))
    if theta in (eps_o_dot.free_symbols | eps_g.free_symbols) or along in eps_g.free_symbols:
        raise RuntimeError(
            "error coordinates still depend on the line direction"
        )  # pragma: no cover
    return eps_o_dot, xi_dot, eps_g


def _law(variant, ell, exact):
    """The guidance law u(ε_O, ξ, γ) of a variant with guide offset ``ell`` (controller L)."""
    S = _symbols()
    a, b, c, v, L = S["a"], S["b"], S["c"], S["v"], S["L"]
    xi, gamma = S["xi"], S["gamma"]
    _, _, eps_g_l = _error_kinematics()
    eps_g = eps_g_l.subs(S["l"], ell)
    xi_r = xi + gamma
    comp = v / L * (sp.sin(gamma) if exact else gamma)  # kinematic compensation of ξ_r drift
    if variant in ("11", "12"):
        return -a * eps_g - (b - a * ell) * xi - c * gamma
    if variant == "13":
        return -a * eps_g - (b - a * ell) * xi_r - (c - b + a * ell) * gamma
    if variant == "20":
        return -a * eps_g - a * (L - ell) * xi - b * xi_r - comp
    # "21" and "22"
    return -a * eps_g - (b + a * (L - ell)) * xi - b * gamma - comp


@cache
def _derive_cached(variant, exact, guide_offset, mismatch):
    S = _symbols()
    L, lp, s = S["L"], S["Lp"], S["s"]
    states = (S["eps_O"], S["xi"], S["gamma"])
    if guide_offset is None:
        ell = L if _GUIDE[variant] == "C" else sp.Integer(0)
    elif guide_offset == "symbolic":
        ell = S["l"]
    else:
        ell = sp.nsimplify(guide_offset)
    eps_o_dot, xi_dot, _ = _error_kinematics()
    u = _law(variant, ell, exact)
    plant = sp.Matrix([eps_o_dot, xi_dot])
    if not mismatch:
        plant = plant.subs(lp, L)
    f = sp.Matrix([plant[0], plant[1], u])
    at_zero = dict.fromkeys(states, 0)
    A = sp.simplify(f.jacobian(states).subs(at_zero))
    A_plant = sp.simplify(plant.jacobian(states).subs(at_zero)).col_join(sp.zeros(1, 3))
    B_plant = sp.Matrix([0, 0, 1])
    K = sp.simplify(-sp.Matrix([[u]]).jacobian(states).subs(at_zero))
    char = sp.Poly(sp.expand((s * sp.eye(3) - A).det()), s)
    coeffs = tuple(sp.factor(cf) for cf in char.all_coeffs())
    if coeffs[0] != 1:  # pragma: no cover - det(sI - A) of a 3x3 is monic
        raise RuntimeError("characteristic polynomial is not monic")
    return DerivedModel(
        variant=variant,
        law=_LAW[variant],
        states=states,
        u=u,
        f=f,
        A=A,
        A_plant=A_plant,
        B_plant=B_plant,
        K=K,
        char_poly=char,
        coefficients=coeffs,
        symbols=dict(S),
        guide_offset=ell,
        exact=exact,
        mismatch=mismatch,
    )


def derive(variant, *, exact=False, guide_offset=None, mismatch=False):
    """Derive the closed-loop error dynamics of a guidance-law variant.

    Parameters
    ----------
    variant : str
        ``"11"``, ``"12"``, ``"13"`` (general law) or ``"20"``, ``"21"``, ``"22"`` (simple law).
    exact : bool
        Use the exact compensation (v/L) sin γ of the simple law (no effect on the general law).
    guide_offset : None, float or ``"symbolic"``
        Distance ℓ of the guide point from O [m]: ``None`` = the variant's own point (0 for O,
        L for C), a number, or ``"symbolic"`` for the symbol ℓ.
    mismatch : bool
        Keep the plant's wheelbase ``Lp`` distinct from the controller's ``L``.

    Returns
    -------
    DerivedModel
    """
    variant = _check_variant(variant)
    if isinstance(guide_offset, (int, float)) and not np.isfinite(guide_offset):
        raise input_error(None, "guide_offset", guide_offset, "a finite distance [m]")
    return _derive_cached(variant, bool(exact), guide_offset, bool(mismatch))


def _matrix_function(matrix, args):
    """Lambdify a sympy matrix into a numpy function returning (..., m, n) arrays."""
    m, n = matrix.shape
    funcs = [[sp.lambdify(args, matrix[i, j], "numpy") for j in range(n)] for i in range(m)]

    def evaluate(*values):
        vals = [np.asarray(x, dtype=float) for x in values]
        shape = np.broadcast_shapes(*(x.shape for x in vals))
        out = np.empty((*shape, m, n))
        for i in range(m):
            for j in range(n):
                out[..., i, j] = np.broadcast_to(funcs[i][j](*vals), shape)
        return out

    return evaluate


@cache
def _plant_function():
    model = derive("11", mismatch=True)
    S = model.symbols
    return (
        _matrix_function(model.A_plant, (S["v"], S["Lp"])),
        _matrix_function(model.B_plant, (S["v"], S["Lp"])),
    )


@cache
def _feedback_function(variant):
    model = derive(variant)
    S = model.symbols
    return _matrix_function(model.K, (S["a"], S["b"], S["c"], S["v"], S["L"]))


def plant_matrices(v, wheelbase_plant):
    """Linearised plant in (ε_O, ξ, γ) with input u = γ̇, vectorised.

    Parameters
    ----------
    v : float or array_like
        Speed of C [m/s].
    wheelbase_plant : float or array_like
        The vehicle's true wheelbase L_p [m].

    Returns
    -------
    A_p : ndarray, shape (..., 3, 3)
    B_p : ndarray, shape (..., 3, 1)
    """
    fa, fb = _plant_function()
    return fa(v, wheelbase_plant), fb(v, wheelbase_plant)


def feedback_row(variant, a, b, c, v, wheelbase):
    """The linearised law as a state-feedback row: u = −K x, vectorised.

    Parameters
    ----------
    variant : str
        Law variant.
    a, b, c : float or array_like
        Gains (``c`` is ignored for the simple law: pass ``None`` or NaN).
    v : float or array_like
        Speed [m/s] (enters the simple law's −(v/L) γ term).
    wheelbase : float or array_like
        The controller's wheelbase L [m].

    Returns
    -------
    ndarray, shape (..., 3)
        K = (k_ε, k_ξ, k_γ).
    """
    variant = _check_variant(variant)
    if c is None or _LAW[variant] == "simple":
        c = 0.0
    return _feedback_function(variant)(a, b, c, v, wheelbase)[..., 0, :]
