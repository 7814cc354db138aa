"""The complete guidance law, written once for numpy, CasADi and sympy (issue 14).

Owns the steering-rate law of every variant (11)–(13), (20)–(22) *as run on the vehicle*: the
feedback on the guide-point errors, the curvature feedforward (simple law (20)/(21)) or the
path-reference feedforward (general law and (22)), and the actuator saturation. The gains come
in already scheduled (``design.gains.GainTable.schedule``); the path references γ_ref, ξ_ref and
their slope dγ_ref/ds come from the caller's path (``design.curvature.reference_profile``).

One source, three evaluators, through the array-module argument ``xp`` (the convention of
:mod:`plant.kinematics`):

- ``xp=numpy``: the Python controller
  (:class:`tricycle_workbench.validation.controllers.LawController`) evaluates it over N runs;
- ``xp=casadi`` (``SX`` symbols): :mod:`design.codegen` builds one ``casadi.Function`` from it
  and generates the C99 the truck runs (``tricycle export -o F.c``);
- ``xp=sympy``: the tests check that it is the derivation's law
  (:func:`design.derivation.derive`'s ``u`` on a straight line, :func:`design.curvature.arc_law`
  on a steady arc).

The arithmetic is written in the order the controller always evaluated it, so that the numpy
evaluation is bit-for-bit the previous controller.

Inputs (:data:`LAW_INPUTS`, each a scalar or an array): ``eps`` ε of the guide point [m]
(left of the chassis-forward direction positive), ``xi`` ξ = ψ − θ_p [rad], ``gamma`` measured
γ [rad], ``v`` measured speed [m/s] (signed; the simple law's caller clamps it to ≥ 0),
``kappa`` path curvature at the projection, chassis-forward sign [1/m], ``gamma_ref``,
``xi_ref`` [rad] and ``dgamma_ref_ds`` [rad/m] (general law and (22)), ``direction`` (+1 on a
forward path, −1 on a reversed one), ``a, b, c`` the scheduled gains (``c`` unused by the
simple law). Parameters: ``wheelbase`` L and ``offset`` ℓ [m] (the table's), the options
``exact`` and ``feedforward`` (:class:`LawParams`), and for the saturation ``steer_rate_max``
[rad/s], ``steer_max`` [rad], ``period`` T [s] (the robot's).
"""

import numpy as np

__all__ = [
    "GAIN_UNITS",
    "LAW_EQUATIONS",
    "LAW_INPUTS",
    "reference_feedforward",
    "saturate",
    "steering_rate",
]

LAW_INPUTS = (
    "eps",
    "xi",
    "gamma",
    "v",
    "kappa",
    "gamma_ref",
    "xi_ref",
    "dgamma_ref_ds",
    "direction",
    "a",
    "b",
    "c",
)

_REF_FF = (
    "ff = dgamma_ref/ds * direction * s_dot,  s_dot = (v cos(gamma) cos(xi) - "
    "l (v/L) sin(gamma) sin(xi)) / (1 - kappa eps)   [rad/s]"
)
#: The law each variant runs, as the C comments print it (ε of the guide point, ℓ its offset).
LAW_EQUATIONS = {
    "11": (
        "(11) general law, guide O:  u = -a eps_O - b (xi - xi_ref) - c (gamma - gamma_ref) + ff",
        _REF_FF,
    ),
    "12": (
        "(12) general law, guide C:  u = -a eps_C - (b - a l) (xi - xi_ref) "
        "- c (gamma - gamma_ref) + ff,  l = L",
        _REF_FF,
    ),
    "13": (
        "(13) general law, guide C:  u = -a eps_C - (b - a l) ((xi - xi_ref) + (gamma - "
        "gamma_ref)) - (c - b + a l) (gamma - gamma_ref) + ff,  l = L",
        _REF_FF,
    ),
    "20": (
        "(20) simple law, guide C:  u = -a eps_C - b xi_r - (v/L) g(gamma) + ff,  "
        "xi_r = xi + gamma",
        "g = sin (exact variant) or identity;  ff = kappa v cos(xi_r) / (1 - kappa eps_C)  "
        "[rad/s] (curvature feedforward, when enabled)",
    ),
    "21": (
        "(21) simple law, guide C:  u = -a eps_C - b xi - (b + v/L) gamma, run as "
        "-a eps_C - b (xi + gamma) - (v/L) g(gamma) + ff",
        "g = sin (exact variant) or identity;  ff = kappa v cos(xi_r) / (1 - kappa eps_C)  "
        "[rad/s] (curvature feedforward, when enabled)",
    ),
    "22": (
        "(22) simple law, guide O:  u = ff - a eps_O - (b + a L) (xi - xi_ref) - b (gamma - "
        "gamma_ref) - (v/L) (g(gamma) - g(gamma_ref))",
        "g = sin (exact variant) or identity;  " + _REF_FF,
    ),
}
#: Units of the gains (u in rad/s, ε in m, angles in rad).
GAIN_UNITS = {"a": "rad/(m s)", "b": "1/s", "c": "1/s (general law only)"}


def _ops(xp):
    """(sin, cos, minimum, maximum) of an array module: numpy, casadi or sympy."""
    if xp is np:
        return np.sin, np.cos, np.minimum, np.maximum
    lo = getattr(xp, "fmin", None) or xp.Min
    hi = getattr(xp, "fmax", None) or xp.Max
    return xp.sin, xp.cos, lo, hi


def reference_feedforward(v, gamma, xi, kappa, eps, dgamma_ref_ds, direction, *, wheelbase,
                          offset, xp=np):  # fmt: skip
    """γ̇_ref = (dγ_ref/ds) · direction · ṡ, with ṡ the guide point's Frenet rate [rad/s]."""
    sin, cos, _, _ = _ops(xp)
    L, ell = wheelbase, offset
    ux, uy = v * cos(gamma), ell * v / L * sin(gamma)
    s_dot = (ux * cos(xi) - uy * sin(xi)) / (1.0 - kappa * eps)
    return dgamma_ref_ds * direction * s_dot


def steering_rate(variant, s, *, wheelbase, offset, exact=True, feedforward=True, xp=np):
    """The law's steering-rate demand before saturation [rad/s].

    Parameters
    ----------
    variant : {"11", "12", "13", "20", "21", "22"}
    s : mapping
        The :data:`LAW_INPUTS` (only those the variant uses are read).
    wheelbase, offset : float or symbol
        L and ℓ [m].
    exact, feedforward : bool
        Simple law: (v/L) sin γ instead of (v/L) γ; (20)/(21) curvature feedforward.
    xp : module
        numpy, casadi or sympy.

    Returns
    -------
    u : array or expression
    """
    sin, cos, _, _ = _ops(xp)
    L, ell = wheelbase, offset
    eps, xi, g, v, kappa = s["eps"], s["xi"], s["gamma"], s["v"], s["kappa"]
    a, b = s["a"], s["b"]
    if variant in ("11", "12", "13", "22"):
        g_ref, xi_ref = s["gamma_ref"], s["xi_ref"]
        ff_ref = reference_feedforward(
            v, g, xi, kappa, eps, s["dgamma_ref_ds"], s["direction"],
            wheelbase=L, offset=ell, xp=xp,
        )  # fmt: skip
    if variant in ("11", "12", "13"):
        c = s["c"]
        dxi, dg = xi - xi_ref, g - g_ref
        if variant == "13":
            u = -a * eps - (b - a * ell) * (dxi + dg) - (c - b + a * ell) * dg
        else:
            u = -a * eps - (b - a * ell) * dxi - c * dg
        return u + ff_ref
    comp = sin if exact else (lambda x: x)
    if variant == "22":
        return (
            ff_ref
            - a * eps
            - (b + a * L) * (xi - xi_ref)
            - b * (g - g_ref)
            - v / L * (comp(g) - comp(g_ref))
        )
    if variant not in ("20", "21"):
        raise ValueError(f"unknown variant {variant!r}")
    u = -a * eps - b * (xi + g) - v / L * comp(g)
    if feedforward:
        u = u + kappa * v * cos(xi + g) / (1.0 - kappa * eps)
    return u


def saturate(u, gamma, *, steer_rate_max, steer_max, period, xp=np):
    """Clip ``u`` to ±u_max and to the rate that keeps γ within ±γ_max after one period.

    ``u ∈ [clip((−γ_max − γ)/T), clip((γ_max − γ)/T)]`` with ``clip`` to ±u_max: the rate
    limit always wins. Returns the saturated demand.
    """
    _, _, fmin, fmax = _ops(xp)
    umax, gmax = steer_rate_max, steer_max
    lo = fmin(fmax((-gmax - gamma) / period, -umax), umax)
    hi = fmin(fmax((gmax - gamma) / period, -umax), umax)
    return fmin(fmax(u, lo), hi)
