"""Tests of tricycle_workbench.design.derivation against an independent numeric closed loop.

The reference here is written directly from SPEC §2–§4 in numpy: the pose of O is built from the
error coordinates on a line of arbitrary direction, the plant rates come from plant.kinematics
(numpy), the controller measures ε_O, ε_C, ξ, ξ_r from the pose geometry and applies the law as
printed in the SPEC, and the Jacobian is taken by central finite differences.
"""

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.derivation import (
    LAWS,
    derive,
    feedback_row,
    guide_point_of,
    law_of,
    plant_matrices,
)
from tricycle_workbench.plant import kinematics as kin

VARIANTS = ("11", "12", "13", "20", "21", "22")
THETA = 0.7  # direction of the reference line: arbitrary, the error model must not depend on it


def numeric_rhs(variant, x, a, b, c, v, L, Lp=None, exact=False, ell=None, theta=THETA):
    """Nonlinear closed-loop error rates from pose geometry (independent of design.*)."""
    Lp = L if Lp is None else Lp
    eps_o, xi, gamma = x
    x_o, y_o, psi = -eps_o * math.sin(theta), eps_o * math.cos(theta), theta + xi
    xd, yd, psid = kin.pose_rates(psi, gamma, v, Lp)

    def lateral(px, py):
        return -px * math.sin(theta) + py * math.cos(theta)

    e_o = lateral(x_o, y_o)
    e_c = lateral(*kin.point_on_axis(x_o, y_o, psi, L))  # the controller's own L
    xi_m = psi - theta
    xi_r = xi_m + gamma
    comp = v / L * (math.sin(gamma) if exact else gamma)
    if ell is not None:  # generalised guide point, (11)/(12) form
        e_g = lateral(*kin.point_on_axis(x_o, y_o, psi, ell))
        u = -a * e_g - (b - a * ell) * xi_m - c * gamma
    elif variant == "11":
        u = -a * e_o - b * xi_m - c * gamma
    elif variant == "12":
        u = -a * e_c - (b - a * L) * xi_m - c * gamma
    elif variant == "13":
        u = -a * e_c - (b - a * L) * xi_r - (c - b + a * L) * gamma
    elif variant == "20":
        u = -a * e_c - b * xi_r - comp
    elif variant == "21":
        u = -a * e_c - b * xi_m - b * gamma - comp
    else:
        u = -a * e_o - (b + a * L) * xi_m - b * gamma - comp
    return np.array([lateral(xd, yd), psid, u])


def numeric_jacobian(variant, a, b, c, v, L, Lp=None, exact=False, ell=None, h=1e-3):
    """Finite-difference Jacobian of :func:`numeric_rhs` at the equilibrium.

    Central differences at steps h and h/2 combined by Richardson extrapolation (error O(h⁴)).
    """

    def central(step):
        J = np.empty((3, 3))
        for j in range(3):
            dx = np.zeros(3)
            dx[j] = step
            J[:, j] = (
                numeric_rhs(variant, dx, a, b, c, v, L, Lp, exact, ell)
                - numeric_rhs(variant, -dx, a, b, c, v, L, Lp, exact, ell)
            ) / (2 * step)
        return J

    return (4.0 * central(h / 2) - central(h)) / 3.0


def _numeric_A(model, a, b, c, v, L, Lp=None):
    S = model.symbols
    subs = {S["a"]: a, S["b"]: b, S["c"]: c, S["v"]: v, S["L"]: L, S["Lp"]: Lp or L}
    return np.array(model.A.subs(subs).evalf(), dtype=float)


gains = st.floats(0.1, 5.0)
speeds = st.floats(0.05, 3.0).flatmap(lambda s: st.sampled_from([s, -s]))
wheelbases = st.floats(0.3, 3.0)


def test_variant_metadata():
    assert set(LAWS) == set(VARIANTS)
    assert [law_of(v) for v in VARIANTS] == ["general"] * 3 + ["simple"] * 3
    assert [guide_point_of(v) for v in VARIANTS] == ["O", "C", "C", "C", "C", "O"]
    with pytest.raises(TricycleInputError):
        derive("14")


def test_error_kinematics_match_spec():
    m = derive("11", mismatch=True)
    S = m.symbols
    eps_o, xi, gamma, v, Lp = S["eps_O"], S["xi"], S["gamma"], S["v"], S["Lp"]
    assert sp.simplify(m.f[0] - v * sp.cos(gamma) * sp.sin(xi)) == 0  # (15)
    assert sp.simplify(m.f[1] - v / Lp * sp.sin(gamma)) == 0  # (16)
    assert m.f[0].free_symbols == {v, gamma, xi} and eps_o not in m.f[1].free_symbols


@pytest.mark.parametrize("variant", ["11", "12", "13"])
def test_general_law_cubic(variant):
    m = derive(variant)
    S = m.symbols
    s, a, b, c, v, L = (S[k] for k in "s a b c v L".split())
    spec = s**3 + c * s**2 + b * v / L * s + a * v**2 / L  # SPEC (17)
    assert sp.expand(m.char_poly.as_expr() - spec) == 0
    assert m.coefficients[0] == 1


@pytest.mark.parametrize("variant", ["20", "21", "22"])
@pytest.mark.parametrize("exact", [False, True])
def test_simple_law_factorises(variant, exact):
    m = derive(variant, exact=exact)
    S = m.symbols
    s, a, b, v, L = (S[k] for k in "s a b v L".split())
    spec = (s**2 + b * s + a * v) * (s + v / L)  # SPEC (23)/(24)
    assert sp.expand(m.char_poly.as_expr() - spec) == 0
    assert S["c"] not in m.char_poly.as_expr().free_symbols


def test_polynomial_independent_of_guide_offset():
    for variant in VARIANTS:
        m = derive(variant, guide_offset="symbolic")
        assert m.symbols["l"] not in m.char_poly.as_expr().free_symbols
        base = derive(variant).char_poly.as_expr()
        assert sp.expand(m.char_poly.as_expr() - base) == 0


def test_exact_simple_law_cancels_drift():
    # (20) exact: ξ_r' = (v/L) sin γ + γ' = −a ε_C − b ξ_r holds exactly (nonlinear).
    m = derive("20", exact=True)
    S = m.symbols
    eps_o, xi, gamma, a, b, L = (S[k] for k in ("eps_O", "xi", "gamma", "a", "b", "L"))
    xi_r_dot = m.f[1] + m.f[2]
    eps_c = eps_o + L * sp.sin(xi)
    assert sp.simplify(xi_r_dot - (-a * eps_c - b * (xi + gamma))) == 0


@settings(max_examples=60, deadline=None)
@given(
    variant=st.sampled_from(VARIANTS),
    a=gains,
    b=gains,
    c=gains,
    v=speeds,
    L=wheelbases,
    ratio=st.floats(0.8, 1.25),
    exact=st.booleans(),
)
def test_jacobian_matches_finite_differences(variant, a, b, c, v, L, ratio, exact):
    Lp = L * ratio
    m = derive(variant, exact=exact, mismatch=True)
    A = _numeric_A(m, a, b, c, v, L, Lp)
    J = numeric_jacobian(variant, a, b, c, v, L, Lp, exact)
    scale = max(1.0, np.max(np.abs(J)))
    np.testing.assert_allclose(A, J, atol=1e-7 * scale, rtol=0)
    # characteristic polynomial of the numeric linearisation vs the derived coefficients
    S = m.symbols
    subs = {S["a"]: a, S["b"]: b, S["c"]: c, S["v"]: v, S["L"]: L, S["Lp"]: Lp}
    derived = np.array([float(cf.subs(subs)) for cf in m.coefficients])
    np.testing.assert_allclose(derived, np.poly(J), rtol=1e-6, atol=1e-7 * scale)


@settings(max_examples=40, deadline=None)
@given(
    variant=st.sampled_from(VARIANTS),
    a=gains,
    b=gains,
    c=gains,
    v=speeds,
    L=wheelbases,
    x=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1.2, 1.2)),
    exact=st.booleans(),
)
def test_nonlinear_rhs_matches_numeric_model(variant, a, b, c, v, L, x, exact):
    m = derive(variant, exact=exact)
    S = m.symbols
    f = sp.lambdify(
        (S["eps_O"], S["xi"], S["gamma"], S["a"], S["b"], S["c"], S["v"], S["L"]), list(m.f)
    )
    got = np.array(f(*x, a, b, c, v, L), dtype=float)
    want = numeric_rhs(variant, x, a, b, c, v, L, exact=exact)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(a=gains, b=gains, c=gains, v=speeds, L=wheelbases, frac=st.floats(-0.5, 1.5))
def test_generalised_guide_point(a, b, c, v, L, frac):
    ell = frac * L
    m = derive("11", guide_offset=ell)
    A = _numeric_A(m, a, b, c, v, L)
    J = numeric_jacobian("11", a, b, c, v, L, ell=ell)
    np.testing.assert_allclose(A, J, atol=1e-7 * max(1.0, np.max(np.abs(J))))


@settings(max_examples=40, deadline=None)
@given(
    variant=st.sampled_from(VARIANTS),
    a=gains,
    b=gains,
    c=gains,
    v=speeds,
    L=wheelbases,
    ratio=st.floats(0.8, 1.25),
)
def test_plant_and_feedback_rows_rebuild_closed_loop(variant, a, b, c, v, L, ratio):
    Lp = L * ratio
    A_p, B_p = plant_matrices(v, Lp)
    K = feedback_row(variant, a, b, c, v, L)
    J = numeric_jacobian(variant, a, b, c, v, L, Lp)
    closed = A_p - B_p @ K[None, :]
    np.testing.assert_allclose(closed, J, atol=1e-7 * max(1.0, np.max(np.abs(J))))


def test_helpers_broadcast():
    v = np.linspace(-1, 1, 7).reshape(7, 1)
    L = np.array([0.8, 1.0, 1.2])
    A, B = plant_matrices(v, L)
    assert A.shape == (7, 3, 3, 3) and B.shape == (7, 3, 3, 1)
    K = feedback_row("20", 1.0, 2.0, None, v, L)
    assert K.shape == (7, 3, 3)
    np.testing.assert_allclose(K[..., 2], 2.0 + v / L)


@settings(max_examples=40, deadline=None)
@given(
    variant=st.sampled_from(["11", "12", "13", "20", "21", "22"]),
    exact=st.booleans(),
    eps=st.floats(-0.3, 0.3),
    xi=st.floats(-0.5, 0.5),
    gamma=st.floats(-0.8, 0.8),
    v=st.floats(0.1, 1.5) | st.floats(-1.5, -0.1),
    theta=st.floats(-math.pi, math.pi),
    gains=st.tuples(st.floats(0.1, 5.0), st.floats(0.1, 5.0), st.floats(0.1, 5.0)),
)
def test_nonlinear_model_matches_the_simulator_at_random_states(
    variant, exact, eps, xi, gamma, v, theta, gains
):
    """design's closed-loop f(x) against plant.vehicle.step, the integrator the simulations use.

    The pose of O is placed at lateral offset ε_O and heading θ_p + ξ from a reference line of
    direction θ_p through the origin; the law's γ̇ (design's own expression) is held over a
    tiny step of the simulator, and the error coordinates measured from the simulated pose
    give the time derivative to compare with f.
    """
    from tricycle_workbench.plant.robot import Robot
    from tricycle_workbench.plant.vehicle import initial_state, step

    m = derive(variant, exact=exact)
    sy = m.symbols
    a, b, c = gains
    L = 1.0
    subs = {sy["a"]: a, sy["b"]: b, sy["c"]: c, sy["v"]: v, sy["L"]: L}
    point = {sy["eps_O"]: eps, sy["xi"]: xi, sy["gamma"]: gamma}
    f = np.array([float(e.subs(subs).subs(point)) for e in m.f])
    u = float(m.u.subs(subs).subs(point))
    robot = Robot(wheelbase=L, steer_lag=0.0, accel_max=None, steer_rate_max=1e6)
    x0, y0 = -eps * math.sin(theta), eps * math.cos(theta)
    state = initial_state(x0, y0, theta + xi, gamma, v=v)
    dt = 1e-6
    new = step(robot, state, v, u, dt, substeps=1)
    eps1 = -math.sin(theta) * new.x[0] + math.cos(theta) * new.y[0]
    xi1 = float(new.psi[0]) - theta
    xi1 = xi + math.remainder(xi1 - xi, 2 * math.pi)
    rate = np.array([(eps1 - eps) / dt, (xi1 - xi) / dt, (float(new.gamma[0]) - gamma) / dt])
    scale = max(1.0, float(np.max(np.abs(f))))
    assert np.max(np.abs(rate - f)) <= 1e-5 * scale
