"""Tests of tricycle_workbench.design.curvature against independent computations.

The independent reference is a purely geometric model written here: the vehicle moves in
the world plane by eq. (8) (re-typed from SPEC §2), the path is a circle, and the errors are
obtained by projecting the guide point onto the circle. Error rates are central differences
of those geometric errors along the world flow; closed-loop Jacobians are central
differences of the error rates. Nothing here uses the Frenet formulas of the module.
"""

import itertools
import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design import curvature as cv

L = 1.0


def _world_rates(pose, u, v):
    _x, _y, psi, gamma = pose
    return np.array(
        [
            v * math.cos(gamma) * math.cos(psi),
            v * math.cos(gamma) * math.sin(psi),
            v / L * math.sin(gamma),
            u,
        ]
    )


def _errors(pose, l, kappa):
    """(ε, ξ, γ) of the guide point at l from O w.r.t. a circle of curvature κ (centre 0)."""
    x, y, psi, gamma = pose
    gx, gy = x + l * math.cos(psi), y + l * math.sin(psi)
    sig = math.copysign(1.0, kappa)
    radius = 1.0 / abs(kappa)
    r, phi = math.hypot(gx, gy), math.atan2(gy, gx)
    eps = sig * (radius - r)
    xi = (psi - (phi + sig * math.pi / 2) + math.pi) % (2 * math.pi) - math.pi
    return np.array([eps, xi, gamma])


def _pose(err, l, kappa, phi=0.4):
    eps, xi, gamma = err
    sig = math.copysign(1.0, kappa)
    r = 1.0 / abs(kappa) - sig * eps
    gx, gy = r * math.cos(phi), r * math.sin(phi)
    psi = phi + sig * math.pi / 2 + xi
    return np.array([gx - l * math.cos(psi), gy - l * math.sin(psi), psi, gamma])


def _error_rates(err, l, kappa, v, law, h=1e-5):
    pose = _pose(err, l, kappa)
    u = law(*err)
    f = _world_rates(pose, u, v)
    return (_errors(pose + h * f, l, kappa) - _errors(pose - h * f, l, kappa)) / (2 * h)


def _fd_jacobian(err0, l, kappa, v, law, h=1e-4):
    cols = []
    for i in range(3):
        d = np.zeros(3)
        d[i] = h
        cols.append(
            (_error_rates(err0 + d, l, kappa, v, law) - _error_rates(err0 - d, l, kappa, v, law))
            / (2 * h)
        )
    return np.array(cols).T


def _close(p, q, tol):
    """Pole sets equal within tol (best matching over permutations)."""
    p, q = np.asarray(p, dtype=complex), np.asarray(q, dtype=complex)
    err = min(np.max(np.abs(p[list(perm)] - q)) for perm in itertools.permutations(range(3)))
    assert err < tol, (p, q)


@settings(max_examples=40, deadline=None)
@given(
    eps=st.floats(-0.2, 0.2),
    xi=st.floats(-0.6, 0.6),
    gamma=st.floats(-1.0, 1.0),
    v=st.floats(-1.0, 1.0),
    kappa=st.sampled_from([-0.8, -0.3, 0.3, 0.8]),
    guide=st.sampled_from(["C", "O"]),
)
def test_frenet_rates_match_geometric_projection(eps, xi, gamma, v, kappa, guide):
    sy = cv.symbols()
    rates = cv.frenet_rates(guide)
    args = [sy[k] for k in ("eps", "xi", "gamma", "v", "L", "kappa")]
    fn = sp.lambdify(args, list(rates[:2]), modules="math")
    l = L if guide == "C" else 0.0
    geo = _error_rates(np.array([eps, xi, gamma]), l, kappa, v, lambda *e: 0.0)
    ours = fn(eps, xi, gamma, v, L, kappa)
    assert abs(geo[0] - ours[0]) < 1e-6
    assert abs(geo[1] - ours[1]) < 1e-6


@pytest.mark.parametrize("guide", ["C", "O", None])
def test_arc_references_are_equilibria(guide):
    sy = cv.symbols()
    eps_dot, xi_dot, _ = cv.frenet_rates(guide)
    g_ref, x_ref = cv.arc_reference_symbolic(guide)
    sub = {sy["eps"]: 0, sy["xi"]: x_ref, sy["gamma"]: g_ref}
    vals = {sy["v"]: 0.7, sy["L"]: 1.3, sy["kappa"]: 0.45, sy["l"]: 0.6}
    for expr in (eps_dot, xi_dot):
        assert abs(float(expr.subs(sub).subs(vals).evalf())) < 1e-12


def test_arc_reference_closed_forms_and_infeasible():
    k = np.array([-0.5, 0.2, 0.8])
    g_c, x_c = cv.arc_reference(k, L, "C")
    np.testing.assert_allclose(np.sin(g_c), k * L, atol=1e-12)
    np.testing.assert_allclose(x_c, -g_c, atol=1e-12)
    g_o, x_o = cv.arc_reference(k, L, "O")
    np.testing.assert_allclose(np.tan(g_o), k * L, atol=1e-12)
    np.testing.assert_allclose(x_o, 0.0, atol=0)
    # paper track: R = 1.24 m, L = 1 m -> γ_ref = 53.8° (SPEC §9)
    assert math.degrees(cv.arc_reference(1 / 1.24, L, "C")[0]) == pytest.approx(53.75, abs=0.01)
    with pytest.raises(TricycleInputError, match="kappa"):
        cv.arc_reference(1.2, L, "C")


def test_feedforward_is_minus_curvature_term():
    sy = cv.symbols()
    ff = cv.simple_feedforward_symbolic()
    expected = (
        sy["kappa"] * sy["v"] * sp.cos(sy["xi"] + sy["gamma"]) / (1 - sy["kappa"] * sy["eps"])
    )
    assert sp.simplify(ff - expected) == 0
    assert cv.simple_feedforward(0.5, 0.2, 0.1, 0.05) == pytest.approx(
        0.5 * 0.2 * math.cos(0.1) / (1 - 0.025)
    )


def test_simple_exact_law_error_dynamics_are_kappa_independent_nonlinear():
    sy = cv.symbols()
    _, xi_dot, _ = cv.frenet_rates("C")
    u = cv.arc_law("20", exact=True)
    xi_r_dot = sp.simplify(xi_dot + u)
    expected = -sy["a"] * sy["eps"] - sy["b"] * (sy["xi"] + sy["gamma"])
    assert sp.simplify(xi_r_dot - expected) == 0


@pytest.mark.parametrize("variant", ["11", "12", "13"])
def test_general_polynomial_on_straight_line_is_eq17(variant):
    a, b, c, v = 0.9, 1.7, 2.6, 0.8
    got = cv.straight_coefficients(variant, a, b, c, v, L)
    np.testing.assert_allclose(got, [1, c, b * v / L, a * v**2 / L], rtol=1e-12)


def test_general_law_guide_o_polynomial_matches_hand_derivation():
    # Hand derivation (tan γ0 = κ L): s³ + c s² + (b v/(L cos γ0) + v² sin²γ0/L²) s
    #                                 + (a v²/L + c v² sin²γ0 / L²)
    m = cv.arc_closed_loop("11")
    sy = m.symbols
    g0 = sp.atan(sy["kappa"] * sy["L"])
    v, Ls = sy["v"], sy["L"]
    c1 = sy["b"] * v / (Ls * sp.cos(g0)) + v**2 * sp.sin(g0) ** 2 / Ls**2
    c0 = sy["a"] * v**2 / Ls + sy["c"] * v**2 * sp.sin(g0) ** 2 / Ls**2
    assert sp.simplify(m.coefficients[2] - c1) == 0
    assert sp.simplify(m.coefficients[3] - c0) == 0
    assert sp.simplify(m.coefficients[1] - sy["c"]) == 0


def _law(variant, a, b, c, v, kappa):
    """Independent numeric law with SPEC §4.3 references (γ_ref, ξ_ref re-typed here)."""
    if variant == "11":
        g0 = math.atan(kappa * L)
        return lambda e, x, g: -a * e - b * x - c * (g - g0)
    if variant in ("12", "13"):
        g0 = math.asin(kappa * L)
        return lambda e, x, g: -a * e - (b - a * L) * (x + g0) - c * (g - g0)
    if variant == "22":  # guide O, O references, exact compensation
        g0 = math.atan(kappa * L)
        return lambda e, x, g: (
            -a * e - (b + a * L) * x - b * (g - g0) - v / L * (math.sin(g) - math.sin(g0))
        )
    return lambda e, x, g: (
        -a * e - b * (x + g) - v / L * math.sin(g) + kappa * v * math.cos(x + g) / (1 - kappa * e)
    )


@pytest.mark.parametrize(
    ("variant", "v", "kappa"),
    [
        ("11", 0.5, 0.6),
        ("11", -0.4, 0.6),
        ("11", -0.4, -0.3),
        ("12", 0.6, 1 / 1.24),
        ("13", 1.0, -0.5),
        ("20", 0.2, 1 / 1.24),
        ("22", 0.5, 0.7),
        ("20", 0.8, -0.4),
    ],
)
def test_arc_poles_match_geometric_closed_loop(variant, v, kappa):
    if variant == "22":
        a, b, c = 10.0, 2.0, None
        err0, l = np.array([0.0, 0.0, math.atan(kappa * L)]), 0.0
    elif variant.startswith("2"):
        a, b, c = 10.0, 2.0, None
        g0 = math.asin(kappa * L)
        err0, l = np.array([0.0, -g0, g0]), L
    else:
        # gains from the straight-line placement (SPEC §4.1 formulas), sign of b from v
        lam, sig, om = 1.0, 0.8, 0.6
        c = lam + 2 * sig
        b = L * (2 * sig * lam + sig**2 + om**2) / v
        a = L * lam * (sig**2 + om**2) / v**2
        if variant == "11":
            err0, l = np.array([0.0, 0.0, math.atan(kappa * L)]), 0.0
        else:
            g0 = math.asin(kappa * L)
            err0, l = np.array([0.0, -g0, g0]), L
    law = _law(variant, a, b, c, v, kappa)
    assert np.max(np.abs(_error_rates(err0, l, kappa, v, law))) < 1e-8  # equilibrium
    jac = _fd_jacobian(err0, l, kappa, v, law)
    _close(np.linalg.eigvals(jac), cv.arc_poles(variant, a, b, c, v, L, kappa), 1e-4)


@settings(max_examples=60, deadline=None)
@given(
    kappa=st.floats(-0.95, 0.95),
    v=st.floats(0.05, 1.5),
    a=st.floats(0.1, 20.0),
    b=st.floats(0.1, 5.0),
)
def test_simple_exact_poles_factor_for_any_kappa(kappa, v, a, b):
    poles = cv.arc_poles("20", a, b, None, v, L, kappa)
    expected = np.concatenate(
        [np.roots([1.0, b, a * v]), [-(v / L) * math.sqrt(1 - (kappa * L) ** 2)]]
    )
    _close(poles, expected, 1e-6 * max(1.0, np.max(np.abs(expected))))


def test_general_poles_shift_with_kappa_and_replacement_restores_them():
    poles = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]
    v = np.array([-0.5, 0.3, 1.0])
    lam, sig, om = 1.0, 0.8, 0.6
    c = np.full(3, lam + 2 * sig)
    b = L * (2 * sig * lam + sig**2 + om**2) / v
    a = L * lam * (sig**2 + om**2) / v**2
    straight, arc = cv.pole_shift("11", a, b, c, v, L, 0.7)
    for row in straight:
        _close(row, poles, 1e-9)
    assert np.min(np.abs(arc - straight)) > 1e-3  # the arc moves every pole
    a2, b2, c2 = cv.replace_poles("11", poles, v, L, 0.7)
    for i in range(3):  # independent check: geometric closed loop about the arc
        law = _law("11", a2[i], b2[i], c2[i], v[i], 0.7)
        err0 = np.array([0.0, 0.0, math.atan(0.7 * L)])
        _close(np.linalg.eigvals(_fd_jacobian(err0, 0.0, 0.7, v[i], law)), poles, 1e-4)
    # distance domain: poles per metre, time poles scale with |v|
    a3, b3, c3 = cv.replace_poles("12", poles, v, L, -0.4, domain="distance")
    for i in range(3):
        law = _law("12", a3[i], b3[i], c3[i], v[i], -0.4)
        g0 = math.asin(-0.4 * L)
        jac = _fd_jacobian(np.array([0.0, -g0, g0]), L, -0.4, v[i], law)
        _close(np.linalg.eigvals(jac), np.array(poles) * abs(v[i]), 1e-4)


def test_replace_poles_refuses_simple_law_and_bad_poles():
    with pytest.raises(TricycleInputError, match="variant"):
        cv.replace_poles("20", [-1, -2, -3], 0.5, L, 0.3)
    with pytest.raises(TricycleInputError, match="poles"):
        cv.replace_poles("11", [1, -2, -3], 0.5, L, 0.3)


def test_simple_linear_variant_has_offset_equilibrium():
    kappa, a, b, v = 1 / 1.24, 5.0, 2.0, 0.2
    eps, gamma = cv.simple_law_arc_equilibrium(kappa, a, v, L)
    law = lambda e, x, g: (  # noqa: E731
        -a * e - b * (x + g) - v / L * g + kappa * v * math.cos(x + g) / (1 - kappa * e)
    )
    err = np.array([eps, -gamma, gamma])  # ξ_r = 0 at the equilibrium
    assert np.max(np.abs(_error_rates(err, L, kappa, v, law))) < 1e-8
    assert abs(eps) > 1e-3  # millimetres off the path: not κ-independent
    with pytest.raises(TricycleInputError, match="exact"):
        cv.arc_closed_loop("20", exact=False)


def test_gains_for_arc_restore_straight_line_polynomial():
    v = np.array([0.3, 0.7])
    lam, sig, om = 1.5, 0.6, 0.9
    c = np.full(2, lam + 2 * sig)
    b = L * (2 * sig * lam + sig**2 + om**2) / v
    a = L * lam * (sig**2 + om**2) / v**2
    a2, b2, c2 = cv.gains_for_arc("13", a, b, c, v, L, -0.6)
    g0 = math.asin(-0.6 * L)
    for i in range(2):
        law = lambda e, x, g, i=i: (  # noqa: E731  (13) with references, re-typed
            -a2[i] * e - (b2[i] - a2[i] * L) * (x + g) - (c2[i] - b2[i] + a2[i] * L) * (g - g0)
        )
        jac = _fd_jacobian(np.array([0.0, -g0, g0]), L, -0.6, v[i], law)
        _close(np.linalg.eigvals(jac), [-lam, -sig + 1j * om, -sig - 1j * om], 1e-4)


def test_exact_reference_rate_and_profile():
    sy = cv.symbols()
    rate_c = cv.reference_rate_symbolic("C")
    assert sp.simplify(rate_c - (sy["kappa"] - sp.sin(sy["gamma"]) / sy["L"])) == 0
    ks = sp.Symbol("kappa_s", real=True)
    rate_o = cv.reference_rate_symbolic("O")
    assert sp.simplify(rate_o - sy["L"] * ks / (1 + sy["L"] ** 2 * sy["kappa"] ** 2)) == 0

    from scipy.integrate import solve_ivp

    from tricycle_workbench.plant import paths

    path = paths.chain(
        (0.0, 0.0), 0.0, [paths.line(1.0), paths.clothoid(1.5, 0.0, 0.6), paths.arc(1 / 0.6, 3.0),
                          paths.line(2.0)],
    )  # fmt: skip
    prof = cv.reference_profile(path, L, "C")
    sol = solve_ivp(
        lambda s, g: path.curvature(np.array([s])) - np.sin(g) / L,
        (0.0, path.length), [0.0], rtol=1e-10, atol=1e-12, dense_output=True, max_step=0.01,
    )  # fmt: skip
    grid = np.linspace(0.0, path.length, 97)
    np.testing.assert_allclose(prof.at(grid)[0], sol.sol(grid)[0], atol=1e-5)
    np.testing.assert_allclose(prof.xi_ref, -prof.gamma_ref)
    # long on the arc the reference approaches the steady-arc value asin(κL) (SPEC §4.3)
    s_end_arc = 2.5 + 3.0 / 0.6
    assert prof.at(np.array([s_end_arc]))[0][0] == pytest.approx(math.asin(0.6 * L), abs=0.02)
    o_prof = cv.reference_profile(path, L, "O")
    np.testing.assert_allclose(o_prof.gamma_ref, np.arctan(path.curvature(o_prof.s) * L))
